"""Benchmark: learned planners' inference latency and training-epoch cost (CPU).

Usage:
    .venv/bin/python bench/bench_learn.py [--bags 4] [--seconds 60] [--runs 200] [--epochs 3]

Generates a small synthetic campus dataset in a temporary SIDEWALK_HOME (2 deg LiDAR, no
camera), scores it with move_base, and then measures, at the default BEV (5 x 128 x 128) and
network width:

- inference per scenario, batch 1, ONE CPU thread (``torch.set_num_threads(1)``): the network
  forward alone, and the BEV built from the scenario's point clouds plus the forward (what
  the ``bc`` planner does per call); median and p95 over ``--runs`` scenarios;
- batched throughput (batch 64, one thread) on cached tensors;
- training (bc) on 2 threads: seconds per epoch and the share spent loading batches from the
  memory-mapped cache (reads + tensor conversion, timed inside the batch iterator).

Prints a markdown table. numba/torch warm-up runs are excluded from every timing.
"""

from __future__ import annotations

import argparse
import os
import platform
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout


def _pct(xs: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(xs), q))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--bags", type=int, default=4)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--runs", type=int, default=200)
    ap.add_argument("--epochs", type=int, default=3)
    args = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="bench-learn-"))
    try:
        run(args, tmp)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def run(args: argparse.Namespace, tmp: Path) -> None:
    os.environ["SIDEWALK_HOME"] = str(tmp / "home")
    os.environ.pop("SIDEWALK_DATABASE_URL", None)
    import torch

    from server.data.bag_arrays import BagArrays
    from server.data.ingest import ingest_paths
    from server.data.scenarios import build_scenario
    from server.db import migrate
    from server.db.engine import get_engine
    from server.db.models import Bag
    from server.db.models import Scenario as ScenarioRow
    from server.eval.evaluate import PlannerSpec, evaluate
    from server.learn.bev import scenario_bev, scenario_state
    from server.learn.cache import build_cache
    from server.learn.checkpoints import load_checkpoint
    from server.learn.train import TrainConfig, train_model
    from server.settings import get_settings
    from server.sim.generate import generate

    home = get_settings().home
    t0 = time.perf_counter()
    paths = generate(
        tmp / "gen",
        bags=args.bags,
        seconds=args.seconds,
        seed=3,
        lidar_h_res_deg=2.0,
        camera=False,
    )
    migrate.upgrade()
    engine = get_engine()
    ingest_paths(paths, "bench", engine=engine, home=home)
    evaluate("bench", [PlannerSpec("move_base")], engine=engine, home=home, jobs=2)
    prep_s = time.perf_counter() - t0

    t0 = time.perf_counter()
    cache = build_cache(engine, home, "bench")
    cache_s = time.perf_counter() - t0
    n = len(cache)

    cfg = TrainConfig(epochs=args.epochs, patience=args.epochs, num_threads=2, device="cpu")
    bc_row = train_model("bc", engine=engine, home=home, dataset="bench", config=cfg)
    clf_row = train_model("classifier", engine=engine, home=home, dataset="bench", config=cfg)
    history = load_checkpoint(engine, home, bc_row.name).meta["history"]
    epochs = history[1:] if len(history) > 1 else history  # epoch 1 pays the page-cache warm-up
    epoch_s = statistics.median(h["epoch_s"] for h in epochs)
    data_share = statistics.median(h["data_s"] / h["epoch_s"] for h in epochs)
    n_train = load_checkpoint(engine, home, bc_row.name).meta["n_scenarios"]["train"]

    torch.set_num_threads(1)
    from sqlmodel import Session, select

    with Session(engine) as s:
        rows = s.exec(
            select(ScenarioRow.odom_index, ScenarioRow.goal_index, Bag.arrays_dir, Bag.history_s)
            .join(Bag)
            .order_by(ScenarioRow.bag_id, ScenarioRow.k)
        ).all()
    pick = np.random.default_rng(0).choice(len(rows), size=min(args.runs, len(rows)), replace=False)
    arrays: dict[str, BagArrays] = {}
    scenarios = []
    for i in pick:
        oi, gi, adir, hist = rows[int(i)]
        arrays.setdefault(adir, BagArrays(home / adir))
        scenarios.append(build_scenario(arrays[adir], oi, gi, history_s=hist))
    bev_cfg = cache.config
    results = []
    for label, row in (("bc", bc_row), ("classifier", clf_row)):
        net = load_checkpoint(engine, home, row.name).model
        fwd, full = [], []
        with torch.inference_mode():
            for k, sc in enumerate(scenarios):
                t_a = time.perf_counter()
                grid = torch.from_numpy(scenario_bev(sc, bev_cfg))[None]
                state = torch.from_numpy(scenario_state(sc, bev_cfg))[None]
                t_b = time.perf_counter()
                net(grid, state)
                t_c = time.perf_counter()
                if k >= 5:  # warm-up
                    fwd.append(t_c - t_b)
                    full.append(t_c - t_a)
            b = min(64, n)
            grid = torch.from_numpy(np.array(cache.bev[:b]))
            state = torch.from_numpy(np.array(cache.state[:b]))
            net(grid, state)
            reps = []
            for _ in range(5):
                t_a = time.perf_counter()
                net(grid, state)
                reps.append(time.perf_counter() - t_a)
        params = sum(p.numel() for p in net.parameters())
        results.append((label, params, fwd, full, b / statistics.median(reps)))

    print(
        f"\n## bench_learn ({platform.processor() or platform.machine()}, "
        f"torch {torch.__version__}, {os.cpu_count()} CPUs)\n"
    )
    print(
        f"dataset: {args.bags} bags x {args.seconds:.0f} s, {n} scenarios "
        f"(prep {prep_s:.1f} s); BEV {bev_cfg.shape} uint8; cache build {cache_s:.2f} s "
        f"({1e3 * cache_s / n:.2f} ms/scenario)\n"
    )
    print(
        "| model | params | forward b=1 median / p95 (ms) | BEV+forward b=1 median / p95 (ms) "
        "| batch 64 (scenarios/s) |"
    )
    print("|---|---|---|---|---|")
    for label, params, fwd, full, thr in results:
        print(
            f"| {label} | {params:,} | {1e3 * statistics.median(fwd):.2f} / "
            f"{1e3 * _pct(fwd, 95):.2f} | {1e3 * statistics.median(full):.2f} / "
            f"{1e3 * _pct(full, 95):.2f} | {thr:,.0f} |"
        )
    print("\n| training (bc, 2 threads) | value |\n|---|---|")
    print(f"| train scenarios | {n_train} |")
    print(f"| epoch (median of epochs 2..) | {epoch_s:.3f} s |")
    print(f"| data loading share | {100 * data_share:.1f} % |")
    print(f"| per-scenario step | {1e3 * epoch_s / max(n_train, 1):.2f} ms |")


if __name__ == "__main__":
    main()
