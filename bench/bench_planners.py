"""Per-scenario wall time of each planner (one core) and whole-`evaluate` throughput (2 cores).

Uses a generated SYNTHETIC campus (made once in bench/out/planners/) and a throwaway database.
No reference implementation runs here (the ROS planners need a ROS install); the navfn
comparison against scikit-image is bench_navfn.py.

    .venv/bin/python bench/bench_planners.py [--scenarios 60] [--jobs 2]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out" / "planners"
PLANNERS = ("straight_line", "move_base", "move_base_social", "human_aware", "cohan")


def main() -> None:
    fmt = argparse.RawDescriptionHelpFormatter
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=fmt)
    ap.add_argument("--scenarios", type=int, default=60, help="scenarios timed per planner")
    ap.add_argument("--jobs", type=int, default=2, help="workers for the evaluate run")
    ap.add_argument("--planners", default=",".join(PLANNERS))
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")  # one core per process, as in evaluate

    from server.data.ingest import ingest_paths
    from server.data.queries import load_scenario
    from server.db import migrate
    from server.db.engine import make_engine
    from server.eval.evaluate import PlannerSpec, evaluate
    from server.planners.registry import make_planner
    from server.sim.generate import generate

    bags = sorted((OUT / "bags").glob("*.bag"))
    if not bags:
        generate(OUT / "bags", robot="jackal", bags=1, seconds=90, seed=31, first_id=1)
        generate(OUT / "bags", robot="spot", bags=1, seconds=90, seed=32, first_id=21)
        bags = sorted((OUT / "bags").glob("*.bag"))
    names = [p.strip() for p in args.planners.split(",") if p.strip()]
    with tempfile.TemporaryDirectory() as tmp:
        home = Path(tmp)
        url = f"sqlite:///{home / 'b.db'}"
        migrate.upgrade(url=url)
        engine = make_engine(url)
        os.environ["SIDEWALK_HOME"] = str(home)
        from server.settings import get_settings

        get_settings.cache_clear()
        ingest_paths(bags, "bench", engine=engine, home=home)
        from sqlmodel import Session, select

        from server.db.models import Scenario

        with Session(engine) as s:
            ids = list(s.exec(select(Scenario.id)).all())
        n_all = len(ids)
        pick = [ids[i] for i in np.linspace(0, n_all - 1, min(args.scenarios, n_all)).astype(int)]
        scenarios = [load_scenario(engine, i) for i in pick]
        print(
            f"{len(bags)} SYNTHETIC bags, {n_all} scenarios; {len(scenarios)} timed per planner, "
            "one process\n"
        )
        print("| planner | median ms | p95 ms | failed |")
        print("|---|---:|---:|---:|")
        for name in names:
            planner = make_planner(name)
            planner.plan(scenarios[0])  # numba compile / cache load
            times, failed = [], 0
            for sc in scenarios:
                t0 = time.perf_counter()
                res = planner.plan(sc)
                times.append(time.perf_counter() - t0)
                failed += int(res.status != "ok")  # failed or partial
            print(
                f"| {name} | {statistics.median(times) * 1e3:.1f} | "
                f"{np.percentile(times, 95) * 1e3:.1f} | {failed} |"
            )
        t0 = time.perf_counter()
        outcomes = evaluate(
            "bench", [PlannerSpec(n) for n in names], engine=engine, home=home, jobs=args.jobs
        )
        dt = time.perf_counter() - t0
        scored = sum(o.n_scored for o in outcomes)
        print(
            f"\nevaluate --jobs {args.jobs}: {scored} (scenario, planner) results in {dt:.1f} s "
            f"= {scored / dt:.1f} results/s, {n_all / dt:.2f} scenarios/s with all "
            f"{len(names)} planners"
        )


if __name__ == "__main__":
    main()
