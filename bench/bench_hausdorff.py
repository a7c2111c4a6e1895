"""Benchmark: server.eval Hausdorff against scipy's directed_hausdorff (both directions).

Usage:
    .venv/bin/python bench/bench_hausdorff.py --pairs 100000 --points 200 --repeats 5

All three variants score the same random pairs of 2-D random-walk paths (metres, fixed
seed). numba compilation is excluded by a warm-up call. Each timing is repeated and the
median is reported; a final check asserts that all results agree to 1e-9 m.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy.spatial.distance import directed_hausdorff

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

from server.eval import hausdorff, hausdorff_many  # noqa: E402


def make_paths(pairs: int, points: int, seed: int) -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Independent 2-D random walks, 0.1 m per-axis step std, as lists of (points, 2)."""
    rng = np.random.default_rng(seed)
    a = np.cumsum(rng.normal(0.0, 0.1, size=(pairs, points, 2)), axis=1)
    b = np.cumsum(rng.normal(0.0, 0.1, size=(pairs, points, 2)), axis=1)
    return list(a), list(b)


def ours_per_pair(pa: list[np.ndarray], pb: list[np.ndarray]) -> np.ndarray:
    return np.array([hausdorff(a, b) for a, b in zip(pa, pb, strict=True)])


def ours_batch(pa: list[np.ndarray], pb: list[np.ndarray]) -> np.ndarray:
    return hausdorff_many(pa, pb)


def reference(pa: list[np.ndarray], pb: list[np.ndarray]) -> np.ndarray:
    return np.array(
        [
            max(directed_hausdorff(a, b)[0], directed_hausdorff(b, a)[0])
            for a, b in zip(pa, pb, strict=True)
        ]
    )


def median_time(
    fn: Callable[[list[np.ndarray], list[np.ndarray]], np.ndarray],
    pa: list[np.ndarray],
    pb: list[np.ndarray],
    repeats: int,
) -> tuple[float, np.ndarray]:
    """Median wall-clock seconds over ``repeats`` runs, and the last run's results."""
    times = []
    result = np.empty(0)
    for _ in range(repeats):
        t0 = time.perf_counter()
        result = fn(pa, pb)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--pairs", type=int, default=100_000)
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)

    pa, pb = make_paths(args.pairs, args.points, args.seed)
    # Warm-up: compile (or load the numba cache) outside the timed region.
    ours_per_pair(pa[:4], pb[:4])
    ours_batch(pa[:4], pb[:4])

    t_ref, r_ref = median_time(reference, pa, pb, args.repeats)
    t_one, r_one = median_time(ours_per_pair, pa, pb, args.repeats)
    t_many, r_many = median_time(ours_batch, pa, pb, args.repeats)

    err = max(np.abs(r_one - r_ref).max(), np.abs(r_many - r_ref).max())
    agree = bool(err <= 1e-9)

    import numba

    print(
        f"{args.pairs} pairs x {args.points} points, median of {args.repeats}; "
        f"python {platform.python_version()}, numpy {np.__version__}, "
        f"numba {numba.__version__} ({numba.get_num_threads()} threads), "
        f"{os.cpu_count()} CPUs"
    )
    print()
    print("| variant | median s | pairs/s | speed-up vs scipy |")
    print("|---|---:|---:|---:|")
    rows = [
        ("scipy directed_hausdorff x2 (reference)", t_ref),
        ("`hausdorff(a, b)` per pair", t_one),
        ("`hausdorff_many` batch", t_many),
    ]
    for name, t in rows:
        print(f"| {name} | {t:.3f} | {args.pairs / t:,.0f} | {t_ref / t:.1f}x |")
    print()
    print(f"max |ours - scipy| = {err:.3g} m -> {'agree' if agree else 'DISAGREE'} (tol 1e-9)")
    return 0 if agree else 1


if __name__ == "__main__":
    raise SystemExit(main())
