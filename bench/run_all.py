"""Run every benchmark in bench/ with its defaults (or only those named on the command line).

    .venv/bin/python bench/run_all.py                  # all of them, in the order below
    .venv/bin/python bench/run_all.py api_load bev     # bench_api_load.py and bench_bev.py only

A benchmark that fails does not stop the others; the exit status is 1 if any failed.
"""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent

SCRIPTS = (
    "bench_hausdorff.py",
    "bench_navfn.py",
    "bench_planners.py",
    "bench_people.py",
    "bench_learn.py",
    "bench_bev.py",
    "bench_api_load.py",
    "bench_overview.py",
    "bench_ingest.py",  # the longest: generates a >= 1 GB bag once into bench/out/
)


def main() -> int:
    wanted = sys.argv[1:]
    scripts = [s for s in SCRIPTS if not wanted or s.removeprefix("bench_")[:-3] in wanted]
    unknown = set(wanted) - {s.removeprefix("bench_")[:-3] for s in SCRIPTS}
    if unknown:
        known = ", ".join(s.removeprefix("bench_")[:-3] for s in SCRIPTS)
        print(f"unknown benchmark(s) {', '.join(sorted(unknown))}; known: {known}")
        return 2
    failed = []
    for script in scripts:
        print(f"\n## {script}\n", flush=True)
        t0 = time.perf_counter()
        rc = subprocess.run([sys.executable, str(HERE / script)], check=False).returncode
        print(f"\n({script}: exit {rc}, {time.perf_counter() - t0:.0f} s)", flush=True)
        if rc != 0:
            failed.append(script)
    if failed:
        print(f"\nfailed: {', '.join(failed)}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
