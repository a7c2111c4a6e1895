"""Benchmark: navfn (potential + gradient path) against scikit-image's MCP_Geometric.

Usage:
    .venv/bin/python bench/bench_navfn.py --size 400 --repeats 7 --scenarios 12

Both planners run on the same navfn costs of a ``size`` x ``size`` costmap (random lethal
blocks inflated with the Jackal footprint, fixed seed), corner to corner. Ours: navfn's bucketed
Dijkstra + gradient descent; theirs: ``MCP_Geometric`` construction + ``find_costs`` +
``traceback`` (compiled Cython). numba compilation is excluded by a warm-up call; timings are
medians over ``repeats``. Then ``MoveBasePlanner.plan`` wall time (median, p95) over scenarios
of a generated campus bag, pinned to one core.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

from server.planners.costmap import inflate  # noqa: E402
from server.planners.navfn import dijkstra_potential, gradient_path, navfn_costs  # noqa: E402


def make_costs(size: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    lethal = np.zeros((size, size), dtype=np.uint8)
    for _ in range(size * size // 800):
        r, c = rng.integers(10, size - 20, size=2)
        h, w = rng.integers(2, 12, size=2)
        lethal[r : r + h, c : c + w] = 254
    lethal[:15, :15] = 0
    lethal[-15:, -15:] = 0
    return navfn_costs(inflate(lethal, 0.05, 0.265, 0.30, 10.0))


def median_time(fn, repeats: int) -> tuple[float, object]:  # noqa: ANN001
    out = fn()
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def bench_grid(size: int, repeats: int) -> None:
    from skimage.graph import MCP_Geometric

    costs = make_costs(size, seed=0)
    start, goal = (5, 5), (size - 6, size - 6)

    def ours() -> np.ndarray:
        pot = dijkstra_potential(costs, start, goal)
        return gradient_path(pot, costs, start, goal)

    c = costs.astype(np.float64)
    c[c >= 254] = np.inf
    c[0, :] = c[-1, :] = c[:, 0] = c[:, -1] = np.inf

    def theirs() -> np.ndarray:
        mcp = MCP_Geometric(c)
        mcp.find_costs([start[::-1]], [goal[::-1]])
        return np.asarray(mcp.traceback(goal[::-1]))

    t_ours, p_ours = median_time(ours, repeats)
    t_theirs, p_theirs = median_time(theirs, repeats)

    def length(p: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(np.asarray(p, float), axis=0), axis=1).sum())

    print(f"grid {size}x{size}, lethal {np.mean(costs == 254):.1%}, {repeats} repeats (median)")
    print(f"  navfn (ours)          {t_ours * 1e3:8.2f} ms   path {length(p_ours):7.1f} cells")
    print(f"  MCP_Geometric (skimg) {t_theirs * 1e3:8.2f} ms   path {length(p_theirs):7.1f} cells")
    print(f"  ratio ours/theirs     {t_ours / t_theirs:8.2f}   (goal <= 2)")


def bench_planner(n_scenarios: int, seconds: float) -> None:
    home = Path(tempfile.mkdtemp(prefix="bench_navfn_"))
    os.environ["SIDEWALK_HOME"] = str(home / "home")
    os.environ.pop("SIDEWALK_DATABASE_URL", None)
    from sqlmodel import Session, select

    from server.data.ingest import ingest_paths
    from server.data.queries import load_scenario
    from server.db import migrate
    from server.db.engine import get_engine
    from server.db.models import Scenario as ScenarioRow
    from server.planners.move_base import MoveBasePlanner
    from server.sim.generate import generate

    [bag] = generate(home / "gen", family="campus", robot="jackal", bags=1, seconds=seconds, seed=5)
    migrate.upgrade()
    engine = get_engine()
    [o] = ingest_paths([bag], "bench", engine=engine, home=home / "home")
    with Session(engine) as s:
        ids = [row.id for row in s.exec(select(ScenarioRow)).all()]
    pick = [ids[i] for i in np.linspace(0, len(ids) - 1, min(n_scenarios, len(ids))).astype(int)]
    scenarios = [load_scenario(engine, i) for i in pick]
    planner = MoveBasePlanner()
    planner.plan(scenarios[0])  # numba warm-up
    times, failed = [], 0
    for sc in scenarios:
        t0 = time.perf_counter()
        r = planner.plan(sc)
        times.append(time.perf_counter() - t0)
        failed += r.failed
    t = np.asarray(times) * 1e3
    n_pts = np.mean([len(s.scans_robot) and sum(len(x) for x in s.scans_robot) for s in scenarios])
    print(f"MoveBasePlanner.plan on {len(t)} campus scenarios (~{n_pts:.0f} LiDAR points each):")
    print(f"  median {np.median(t):.1f} ms   p95 {np.percentile(t, 95):.1f} ms   failed {failed}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--scenarios", type=int, default=12)
    ap.add_argument("--seconds", type=float, default=40.0, help="length of the generated bag")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})  # one core
    bench_grid(args.size, args.repeats)
    bench_planner(args.scenarios, args.seconds)


if __name__ == "__main__":
    main()
