"""Benchmark: ``server.perception.people.detect_people`` against synthetic ground truth.

Usage:
    .venv/bin/python bench/bench_people.py --seeds 1 2 3 --seconds 60 --robots jackal spot

Generates campus bags (``server.sim.generate``) into a temporary SIDEWALK_HOME, ingests them,
runs the detector on every scenario and scores it against the bags' ground-truth people at t
(``BagArrays.people_at``), converted to the robot frame at t.

Matching: Hungarian assignment (scipy ``linear_sum_assignment``) on centre distance, a pair
counts when <= 0.5 m. Detections are matched against *all* ground-truth people, so a correct
detection of a barely visible person is never a false positive.
Visible ground truth (the recall denominator): within ``--range`` m of the robot and with at
least ``--min-points`` returns of the scan at t within 0.35 m of its centre at z 0.1-1.5 m.
Velocity error: median |v_est - v_gt| (m/s) over matched pairs, all and walking (|v_gt| > 0.3).
Wall time: the detector alone per scenario (pure numpy/scipy, no compilation), median.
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
from scipy.optimize import linear_sum_assignment
from scipy.spatial import cKDTree

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # run from a checkout

MATCH_M = 0.5
WALKING_MPS = 0.3


def visible_mask(
    gt_xy: np.ndarray, scan: np.ndarray, range_m: float, min_points: int
) -> np.ndarray:
    """The ground-truth rule: in range and with enough body-height returns at t."""
    if not len(gt_xy):
        return np.zeros(0, dtype=bool)
    body = scan[(scan[:, 2] >= 0.1) & (scan[:, 2] <= 1.5), :2]
    if not len(body):
        return np.zeros(len(gt_xy), dtype=bool)
    hits = np.asarray(cKDTree(body).query_ball_point(gt_xy, 0.35, return_length=True))
    return (np.hypot(gt_xy[:, 0], gt_xy[:, 1]) <= range_m) & (hits >= min_points)


def score(det: np.ndarray, gt: np.ndarray, visible: np.ndarray) -> dict[str, object]:
    """det (n, 4), gt (m, 4) x, y, vx, vy robot frame -> counts and velocity errors."""
    tp = tp_vis = 0
    v_err: list[float] = []
    v_err_walk: list[float] = []
    if len(det) and len(gt):
        cost = np.hypot(*(det[:, None, :2] - gt[None, :, :2]).transpose(2, 0, 1))
        rows, cols = linear_sum_assignment(cost)
        for r, c in zip(rows, cols, strict=True):
            if cost[r, c] <= MATCH_M:
                tp += 1
                tp_vis += int(visible[c])
                e = float(np.hypot(*(det[r, 2:] - gt[c, 2:])))
                v_err.append(e)
                if np.hypot(*gt[c, 2:]) > WALKING_MPS:
                    v_err_walk.append(e)
    return {
        "tp": tp,
        "fp": len(det) - tp,
        "tp_vis": tp_vis,
        "n_vis": int(visible.sum()),
        "v_err": v_err,
        "v_err_walk": v_err_walk,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--seconds", type=float, default=60.0)
    parser.add_argument("--robots", nargs="+", default=["jackal", "spot"])
    parser.add_argument("--range", type=float, default=12.0, dest="range_m")
    parser.add_argument("--min-points", type=int, default=6)
    args = parser.parse_args(argv)

    tmp = Path(tempfile.mkdtemp(prefix="bench_people_"))
    home = tmp / "home"
    os.environ["SIDEWALK_HOME"] = str(home)
    os.environ.pop("SIDEWALK_DATABASE_URL", None)
    from sqlmodel import Session

    from server.data.bag_arrays import BagArrays
    from server.data.frames import to_robot_frame
    from server.data.ingest import ingest_paths
    from server.data.queries import load_scenario
    from server.db import migrate
    from server.db.engine import get_engine
    from server.db.models import Bag
    from server.perception.people import detect_people
    from server.sim.generate import generate
    from server.usecases.scenarios import list_scenarios

    migrate.upgrade()
    engine = get_engine()
    bag_id = 1
    print(
        "| robot | seed | scenarios | visible GT | detections | precision | recall "
        "| median v err (m/s) | walking v err (m/s) | median detector ms |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    totals: dict[str, list] = {k: [] for k in ("tp", "fp", "tp_vis", "n_vis", "v", "vw", "ms")}
    for robot in args.robots:
        for seed in args.seeds:
            paths = generate(
                tmp / "bags",
                robot=robot,
                bags=1,
                seconds=args.seconds,
                seed=seed,
                lidar_h_res_deg=2.0,
                camera=False,
                first_id=bag_id,
            )
            bag_id += 1
            ingest_paths(paths, "bench", engine=engine, home=home)
            with Session(engine) as s:
                page = list_scenarios(s, dataset="bench", bag=paths[0].name, limit=None)
            items = page.items
            agg: dict[str, list] = {k: [] for k in totals}
            for it in items:
                sc = load_scenario(engine, it["id"])
                with Session(engine) as s:
                    b = s.get(Bag, it["bag_id"])
                    assert b is not None
                    arrays_dir = b.arrays_dir
                _, p = BagArrays(home / arrays_dir).people_at(sc.t_ns)
                p = np.asarray(p, dtype=np.float64)
                yaw = float(sc.pose_odom[2])
                c, s_ = np.cos(-yaw), np.sin(-yaw)
                gt = np.zeros((len(p), 4))
                if len(p):
                    gt[:, :2] = to_robot_frame(p[:, :2], sc.pose_odom)
                    gt[:, 2] = c * p[:, 2] - s_ * p[:, 3]
                    gt[:, 3] = s_ * p[:, 2] + c * p[:, 3]
                t0 = time.perf_counter()
                people = detect_people(sc)
                agg["ms"].append((time.perf_counter() - t0) * 1e3)
                det = np.array([[q.x_m, q.y_m, q.vx_mps, q.vy_mps] for q in people]).reshape(-1, 4)
                vis = visible_mask(gt[:, :2], sc.scans_robot[-1], args.range_m, args.min_points)
                r = score(det, gt, vis)
                for k in ("tp", "fp", "tp_vis", "n_vis"):
                    agg[k].append(r[k])
                agg["v"] += r["v_err"]
                agg["vw"] += r["v_err_walk"]
            for k in totals:
                totals[k] += agg[k]
            print(_row(robot, str(seed), len(items), agg))
    print(_row("all", "-", len(totals["ms"]), totals))
    print(
        f"\nmatch <= {MATCH_M} m (Hungarian); visible GT = within {args.range_m} m and >= "
        f"{args.min_points} returns (z 0.1-1.5 m) within 0.35 m in the scan at t; "
        f"walking = |v_gt| > {WALKING_MPS} m/s"
    )
    return 0


def _row(robot: str, seed: str, n: int, a: dict[str, list]) -> str:
    tp, fp, tp_vis, n_vis = sum(a["tp"]), sum(a["fp"]), sum(a["tp_vis"]), sum(a["n_vis"])
    prec = tp / (tp + fp) if tp + fp else float("nan")
    rec = tp_vis / n_vis if n_vis else float("nan")
    v = statistics.median(a["v"]) if a["v"] else float("nan")
    vw = statistics.median(a["vw"]) if a["vw"] else float("nan")
    ms = statistics.median(a["ms"]) if a["ms"] else float("nan")
    return (
        f"| {robot} | {seed} | {n} | {n_vis} | {tp + fp} | {prec:.3f} | {rec:.3f} "
        f"| {v:.3f} (n={len(a['v'])}) | {vw:.3f} (n={len(a['vw'])}) | {ms:.1f} |"
    )


if __name__ == "__main__":
    raise SystemExit(main())
