"""Sidecars: situations inside the bag, tags merged across calls, no overwriting."""

from __future__ import annotations

import csv

import pytest
from rosbags.highlevel import AnyReader

from server.sim.generate import generate
from server.sim.situations import SCAND_TAGS


def _rows(path):
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


def test_situations_cover_the_bag(campus_jackal):
    rows = [
        r for r in _rows(campus_jackal.parent / "situations.csv") if r["bag"] == campus_jackal.name
    ]
    with AnyReader([campus_jackal]) as reader:
        duration_s = reader.duration * 1e-9
    assert rows and rows[0]["t_start_s"] == "0.00"
    prev_end = 0.0
    for r in rows:
        t0, t1 = float(r["t_start_s"]), float(r["t_end_s"])
        assert r["situation"] in SCAND_TAGS
        assert 0.0 <= t0 < t1 <= duration_s + 0.05
        assert abs(t0 - prev_end) < 0.05  # contiguous, time ordered
        prev_end = t1
    tags = {r["bag"]: r["tags"] for r in _rows(campus_jackal.parent / "tags.csv")}
    expected = {SCAND_TAGS[r["situation"]] for r in rows}
    assert set(tags[campus_jackal.name].split(", ")) == expected
    text = (campus_jackal.parent / "SYNTHETIC.md").read_text()
    assert "synthetic" in text.lower() and campus_jackal.name in text


def test_tags_merge_refuse_overwrite_and_no_partials(tmp_path):
    progress = []
    first = generate(
        tmp_path, robot="jackal", seconds=4.0, seed=5, camera=False, progress=progress.append
    )
    second = generate(
        tmp_path, robot="spot", seconds=4.0, seed=5, bags=2, first_id=21, camera=False
    )
    assert progress[-1] == 1.0 and all(0 <= p <= 1 for p in progress)
    names = {p.name for p in first + second}
    assert {r["bag"] for r in _rows(tmp_path / "tags.csv")} == names
    assert {r["bag"] for r in _rows(tmp_path / "situations.csv")} == names
    md = (tmp_path / "SYNTHETIC.md").read_text()
    assert all(n in md for n in names)
    before = first[0].read_bytes()
    with pytest.raises(ValueError, match="refusing to overwrite"):
        generate(tmp_path, robot="jackal", seconds=4.0, seed=5)
    assert first[0].read_bytes() == before
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    assert sorted(p.name for p in tmp_path.glob("*.bag")) == sorted(names)
