"""Batch evaluation: run planners over a dataset's scenarios and store one score each.

Resumable: scenarios that already have a score for the planner config are skipped, and
scores are committed per chunk as they are produced. Work is split into chunks of one bag's
scenarios so a worker opens each bag's arrays once.
"""

from __future__ import annotations

import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy.engine import Engine
from sqlmodel import Session, col, select

from server.data.bag_arrays import BagArrays
from server.data.queries import dataset_id
from server.data.scenarios import build_scenario
from server.db.models import Bag, PlannerConfig, Scenario, Score
from server.eval.hausdorff import hausdorff
from server.eval.trajectory_metrics import ade_fde, frechet_resampled
from server.planners.base import config_dict, config_hash
from server.planners.registry import make_planner

CHUNK = 256  # scenarios per work item: small enough to resume finely, large enough to amortise


class EvaluateError(ValueError):
    """Bad evaluation request (unknown dataset, empty dataset...)."""


@dataclass(frozen=True)
class PlannerSpec:
    """A planner and its parameter overrides."""

    name: str
    overrides: tuple[tuple[str, Any], ...] = ()
    config_file: Path | None = None  # YAML/JSON parameters, applied before the overrides


@dataclass
class EvalOutcome:
    """What one planner config's evaluation did."""

    planner: str
    planner_config_id: int
    n_scored: int
    n_already: int
    elapsed_s: float


@dataclass(frozen=True)
class _Work:
    arrays_dir: str
    history_s: float
    items: tuple[tuple[int, int, int], ...]  # scenario id, odom index, goal index
    planner: str
    config: dict[str, Any]


def score_path(path_robot: Any, demo_robot: Any) -> dict[str, float | None]:
    """The paper's metric plus the secondary ones for a planned path against a demonstration.

    A failed plan (no points) scores Hausdorff = inf: never compliant, always a deviation.
    """
    if len(path_robot) == 0:
        return {"hausdorff": math.inf, "frechet": None, "ade": None, "fde": None}
    ade, fde = ade_fde(path_robot, demo_robot)
    return {
        "hausdorff": hausdorff(path_robot, demo_robot),
        "frechet": frechet_resampled(path_robot, demo_robot),
        "ade": ade,
        "fde": fde,
    }


def _one_thread_per_worker() -> None:
    """Workers already fill the cores: nested BLAS/OpenMP/torch threads only contend (and
    OpenMP spin-waits), which made a 2 ms network forward take ~40 ms."""
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["OPENBLAS_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    if "torch" in sys.modules:
        sys.modules["torch"].set_num_threads(1)


def _run_work(work: _Work) -> list[dict[str, Any]]:
    planner = make_planner(work.planner, work.config)
    arrays = BagArrays(Path(work.arrays_dir))
    out = []
    for sid, i, j in work.items:
        sc = build_scenario(arrays, i, j, history_s=work.history_s, scenario_id=sid)
        result = planner.plan(sc)
        out.append(
            {
                "scenario_id": sid,
                **score_path(result.path_robot, sc.demo_robot),
                "duration_s": result.duration_s,
                "n_path": int(result.path_robot.shape[0]),
            }
        )
    return out


def planner_config_row(session: Session, planner_name: str, config: Any) -> PlannerConfig:
    """The stored row for a planner config (created on first use)."""
    h = config_hash(planner_name, config)
    row = session.exec(
        select(PlannerConfig).where(
            PlannerConfig.planner == planner_name, PlannerConfig.config_hash == h
        )
    ).first()
    if row is None:
        row = PlannerConfig(planner=planner_name, config_hash=h, config=config_dict(config))
        session.add(row)
        session.commit()
        session.refresh(row)
    return row


def evaluate(
    dataset: str,
    planners: Sequence[PlannerSpec],
    *,
    engine: Engine,
    home: Path,
    jobs: int = 1,
    progress: Callable[[str, int, int], None] | None = None,
) -> list[EvalOutcome]:
    """Score every scenario of ``dataset`` with each planner; returns one outcome per planner."""
    outcomes = []
    with Session(engine) as session:
        try:
            ds_id = dataset_id(session, dataset)
        except LookupError as exc:
            raise EvaluateError(str(exc)) from exc
    for spec in planners:
        planner = make_planner(spec.name, dict(spec.overrides), spec.config_file)
        t_start = time.perf_counter()
        with Session(engine) as session:
            pc = planner_config_row(session, spec.name, planner.config)
            pc_id = pc.id
            assert pc_id is not None
            done_ids = select(Score.scenario_id).where(Score.planner_config_id == pc_id)
            rows = session.exec(
                select(
                    Scenario.id,
                    Scenario.odom_index,
                    Scenario.goal_index,
                    Bag.arrays_dir,
                    Bag.history_s,
                )
                .join(Bag)
                .where(Bag.dataset_id == ds_id, col(Scenario.id).not_in(done_ids))
                .order_by(Scenario.bag_id, Scenario.k)
            ).all()
            n_total = session.exec(
                select(Scenario.id).join(Bag).where(Bag.dataset_id == ds_id)
            ).all()
        works: list[_Work] = []
        by_bag: dict[tuple[str, float], list[tuple[int, int, int]]] = {}
        for sid, i, j, adir, hist in rows:
            by_bag.setdefault((adir, hist), []).append((sid, i, j))
        cfg = config_dict(planner.config)
        for (adir, hist), items in by_bag.items():
            for k in range(0, len(items), CHUNK):
                works.append(
                    _Work(str(home / adir), hist, tuple(items[k : k + CHUNK]), spec.name, cfg)
                )
        n_done = 0
        total = len(rows)
        if progress is not None:
            progress(spec.name, 0, total)

        def store(scores: list[dict[str, Any]], pc_id: int = pc_id) -> None:
            with Session(engine) as s:
                s.add_all(Score(planner_config_id=pc_id, **r) for r in scores)
                s.commit()

        if jobs <= 1 or len(works) <= 1:
            for w in works:
                res = _run_work(w)
                store(res)
                n_done += len(res)
                if progress is not None:
                    progress(spec.name, n_done, total)
        else:
            with ProcessPoolExecutor(max_workers=jobs, initializer=_one_thread_per_worker) as pool:
                futures = [pool.submit(_run_work, w) for w in works]
                for fut in as_completed(futures):
                    res = fut.result()
                    store(res)
                    n_done += len(res)
                    if progress is not None:
                        progress(spec.name, n_done, total)
        outcomes.append(
            EvalOutcome(
                spec.name, pc_id, n_done, len(n_total) - total, time.perf_counter() - t_start
            )
        )
    return outcomes
