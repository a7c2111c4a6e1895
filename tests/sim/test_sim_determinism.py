"""Same arguments → byte-identical bags and sidecars; another seed → different bytes."""

from __future__ import annotations

import hashlib

from server.sim.generate import generate


def _digests(folder):
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest() for p in sorted(folder.iterdir())}


def test_same_seed_same_bytes_other_seed_differs(tmp_path):
    kw = {"family": "campus", "robot": "jackal", "seconds": 6.0, "camera": True}
    generate(tmp_path / "a", seed=11, **kw)
    generate(tmp_path / "b", seed=11, **kw)
    generate(tmp_path / "c", seed=12, **kw)
    a, b, c = (_digests(tmp_path / x) for x in "abc")
    assert a == b
    bag_a = next(v for k, v in a.items() if k.endswith(".bag"))
    bag_c = next(v for k, v in c.items() if k.endswith(".bag"))
    assert bag_a != bag_c
