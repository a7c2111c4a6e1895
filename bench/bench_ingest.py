"""Ingest throughput on a >= 1 GB generated bag vs iterating its raw messages with rosbags.

Each measurement runs in a fresh subprocess so its peak RSS is its own; reference and ours
alternate, so both see the same machine load. Prints seconds, MB/s, CPU seconds (all threads)
and peak RSS for both, medians over ``--repeats``, and their throughput ratio (goal >= 0.5):
the ratio of the medians and the median of the per-pair ratios.

    .venv/bin/python bench/bench_ingest.py [--gb 1.0] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out"

REFERENCE = r"""
import json, resource, sys, time
from pathlib import Path
from rosbags.highlevel import AnyReader
path = Path(sys.argv[1]); topics = set(json.loads(sys.argv[2]))
t0 = time.perf_counter(); n = 0; nbytes = 0
r0 = resource.getrusage(resource.RUSAGE_SELF)
with AnyReader([path]) as reader:
    conns = [c for c in reader.connections if c.topic in topics]
    for _c, _t, raw in reader.messages(connections=conns):
        n += 1; nbytes += len(raw)
dt = time.perf_counter() - t0
r = resource.getrusage(resource.RUSAGE_SELF)
print(json.dumps({"seconds": dt, "messages": n, "payload_bytes": nbytes,
                  "cpu_s": r.ru_utime + r.ru_stime - r0.ru_utime - r0.ru_stime,
                  "rss_mb": r.ru_maxrss / 1024}))
"""

OURS = r"""
import json, resource, sys, time
from pathlib import Path
home = Path(sys.argv[2])
from server.db.engine import make_engine
from server.db import migrate
from server.data.ingest import ingest_bag
url = f"sqlite:///{home / 'bench.db'}"
home.mkdir(parents=True, exist_ok=True)
migrate.upgrade(url=url)
engine = make_engine(url)
t0 = time.perf_counter()
r0 = resource.getrusage(resource.RUSAGE_SELF)
o = ingest_bag(Path(sys.argv[1]), "bench", engine=engine, arrays_root=home / "arrays", home=home)
dt = time.perf_counter() - t0
r = resource.getrusage(resource.RUSAGE_SELF)
assert o.status == "ingested", o.message
print(json.dumps({"seconds": dt, "scenarios": o.n_scenarios,
                  "cpu_s": r.ru_utime + r.ru_stime - r0.ru_utime - r0.ru_stime,
                  "rss_mb": r.ru_maxrss / 1024}))
"""


def big_bag(gb: float) -> Path:
    """A generated Jackal campus bag of at least ``gb`` GB (made once, kept in bench/out)."""
    from server.sim.generate import generate

    OUT.mkdir(parents=True, exist_ok=True)
    existing = sorted(OUT.glob("big-*/*.bag"))
    for p in existing:
        if p.stat().st_size >= gb * 1e9:
            return p
    # VLP-16 at its real 0.2 deg resolution: ~28,800 points (~634 kB) per scan, 10 Hz.
    seconds = max(60.0, gb * 1e9 / 5.0e6)  # ~5.9 MB/s of LZ4-compressed bag at 0.2 deg
    folder = OUT / f"big-{gb:g}"
    print(
        f"generating a >= {gb:g} GB synthetic bag ({seconds:.0f} s at 0.2 deg) in {folder} ...",
        file=sys.stderr,
    )
    t0 = time.perf_counter()
    paths = generate(
        folder,
        family="campus",
        robot="jackal",
        bags=1,
        seconds=seconds,
        seed=11,
        lidar_h_res_deg=0.2,
        first_id=900,
    )
    print(f"  generated in {time.perf_counter() - t0:.0f} s", file=sys.stderr)
    return paths[0]


def run_py(code: str, *args: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    res = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, env=env, check=False
    )
    if res.returncode != 0:
        raise SystemExit(f"benchmark subprocess failed:\n{res.stderr}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def main() -> None:
    fmt = argparse.RawDescriptionHelpFormatter
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=fmt)
    ap.add_argument("--gb", type=float, default=1.0, help="minimum bag size in GB")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--bag", type=Path, default=None, help="use this bag instead of generating one")
    args = ap.parse_args()
    bag = args.bag or big_bag(args.gb)
    OUT.mkdir(parents=True, exist_ok=True)
    size_mb = bag.stat().st_size / 1e6
    from server.data.topic_map import load_topic_map

    tm = load_topic_map()
    jackal = tm.robots["jackal"]
    topics = [
        *jackal.odometry,
        *jackal.lidar,
        *jackal.joystick,
        *jackal.cameras,
        tm.people_gt,
        "/tf",
        "/tf_static",
    ]
    ours, ref = [], []
    for _ in range(args.repeats):
        ref.append(run_py(REFERENCE, str(bag), json.dumps(topics)))
        with tempfile.TemporaryDirectory(dir=OUT) as tmp:
            ours.append(run_py(OURS, str(bag), tmp))
    ref_s = statistics.median(r["seconds"] for r in ref)
    our_s = statistics.median(r["seconds"] for r in ours)
    paired = statistics.median(r["seconds"] / o["seconds"] for r, o in zip(ref, ours, strict=True))
    print(
        f"bag: {bag.name}, {size_mb:.0f} MB, {ours[0]['scenarios']} scenarios; "
        f"median of {args.repeats}"
    )
    print("| what | seconds | MB/s | CPU s | peak RSS (MB) |")
    print("|---|---|---|---|---|")
    for name, runs, secs in (
        ("rosbags raw iteration (reference)", ref, ref_s),
        ("sidewalk ingest (ours)", ours, our_s),
    ):
        cpu = statistics.median(r["cpu_s"] for r in runs)
        rss = statistics.median(r["rss_mb"] for r in runs)
        print(f"| {name} | {secs:.2f} | {size_mb / secs:.0f} | {cpu:.2f} | {rss:.0f} |")
    print(
        f"ratio ours/reference throughput: {ref_s / our_s:.2f} (medians), "
        f"{paired:.2f} (median of per-pair ratios); goal >= 0.5"
    )
    print(
        "per pair (reference s, ours s): "
        + ", ".join(
            f"({r['seconds']:.2f}, {o['seconds']:.2f})" for r, o in zip(ref, ours, strict=True)
        )
    )


if __name__ == "__main__":
    main()
