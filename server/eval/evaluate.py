"""Batch evaluation: run planners over a dataset's scenarios and store one score each.

Resumable: scenarios that already have a score for the planner config are skipped, and
scores are committed per chunk as they are produced, with an insert that ignores a row already
there (the (scenario, planner config) unique constraint), so a rerun, a resumed job or two
runs racing never duplicate a result. Work is split into chunks of one bag's scenarios so a
worker opens each bag's arrays once; where it runs is an executor (server.eval.executors).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy.engine import Engine
from sqlalchemy.exc import IntegrityError
from sqlmodel import Session, col, func, select

from server.data.bag_arrays import BagArrays
from server.data.queries import dataset_id
from server.data.scenarios import build_scenario
from server.db.models import Bag, PlannerConfig, Scenario, Score
from server.db.query import select_columns
from server.eval.executors import Executor, make_executor
from server.eval.hausdorff import hausdorff
from server.eval.stored_paths import PATH_KEY, encode_path, insert_paths, split_paths
from server.eval.trajectory_metrics import ade_fde, frechet_resampled
from server.planners.base import PlanResult, config_dict, config_hash
from server.planners.registry import make_planner

CHUNK = 256  # scenarios per work item: small enough to resume finely, large enough to amortise
JOB_CHUNK = 16  # for API jobs: a cancel waits for at most two of these per worker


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
    stopped: bool = False  # should_stop() ended it before every scenario was scored
    # bc / hybrid: the checkpoint used (server.learn.checkpoints.CheckpointInfo.to_dict: name,
    # content_hash, selected = "parameter" | "newest of dataset" | "newest"); else None
    checkpoint: dict[str, Any] | None = None


@dataclass(frozen=True)
class _Work:
    arrays_dir: str
    history_s: float
    items: tuple[tuple[int, int, int], ...]  # scenario id, odom index, goal index
    planner: str
    config: dict[str, Any]


def score_path(path_robot: Any, demo_robot: Any) -> dict[str, float | None]:
    """The paper's metric plus the secondary ones for a path against a demonstration.

    For a planner's answer use :func:`score_plan`, which applies the status rule; this scores
    a bare path (e.g. one supplied to ``sidewalk score``). An empty path scores Hausdorff = inf.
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


def score_plan(result: PlanResult, demo_robot: Any) -> dict[str, Any]:
    """The one scoring rule for every planner's :class:`PlanResult`.

    - ``failed``: Hausdorff = inf (null in JSON) and no secondary metric (None): never
      compliant, always a deviation, whatever the planner;
    - ``partial``: the path is scored as planned, and the status flags it;
    - ``ok``: the path is scored.

    Returns ``{"hausdorff", "frechet", "ade", "fde", "status", "reason"}``, the fields of a
    stored ``Score`` row that come from the plan.
    """
    if result.status == "failed":
        metrics: dict[str, float | None] = {
            "hausdorff": math.inf,
            "frechet": None,
            "ade": None,
            "fde": None,
        }
    else:
        metrics = score_path(result.path_robot, demo_robot)
    return {**metrics, "status": result.status, "reason": result.reason}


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
                **score_plan(result, sc.demo_robot),
                "duration_s": result.duration_s,
                "n_path": int(result.path_robot.shape[0]),
                PATH_KEY: encode_path(result.path_robot),  # stored apart (G2: review layers)
            }
        )
    return out


def planner_config_row(session: Session, planner_name: str, config: Any) -> PlannerConfig:
    """The stored row for a planner config (created on first use, race-safe)."""
    h = config_hash(planner_name, config)
    query = select(PlannerConfig).where(
        PlannerConfig.planner == planner_name, PlannerConfig.config_hash == h
    )
    row = session.exec(query).first()
    if row is None:
        try:
            row = PlannerConfig(planner=planner_name, config_hash=h, config=config_dict(config))
            session.add(row)
            session.commit()
            session.refresh(row)
        except IntegrityError:  # another process created it between our select and insert
            session.rollback()
            row = session.exec(query).one()
    return row


def store_scores(engine: Engine, planner_config_id: int, scores: Sequence[dict[str, Any]]) -> int:
    """Insert scores, ignoring any (scenario, config) already stored; returns how many were new."""
    if not scores:
        return 0
    scores, paths = split_paths(scores)  # G2: rows may carry their path (PATH_KEY)
    rows = [
        Score(planner_config_id=planner_config_id, **r).model_dump(exclude={"id"}) for r in scores
    ]
    if engine.dialect.name == "postgresql":
        from sqlalchemy.dialects.postgresql import insert
    else:
        from sqlalchemy.dialects.sqlite import insert
    stmt = insert(Score).on_conflict_do_nothing(index_elements=["scenario_id", "planner_config_id"])
    with engine.begin() as conn:
        n_new = int(conn.execute(stmt, rows).rowcount or 0)
        insert_paths(conn, planner_config_id, paths)  # G2: the scored paths, same transaction
        return n_new


def count_scores(session: Session, dataset_id_: int, planner_config_id: int) -> int:
    """How many of the dataset's scenarios already have a score for the config."""
    return int(
        session.exec(
            select(func.count(col(Score.id)))
            .join(Scenario, col(Scenario.id) == col(Score.scenario_id))
            .join(Bag, col(Bag.id) == col(Scenario.bag_id))
            .where(Bag.dataset_id == dataset_id_, Score.planner_config_id == planner_config_id)
        ).one()
    )


def count_scenarios(session: Session, dataset_id_: int) -> int:
    return int(
        session.exec(
            select(func.count(col(Scenario.id))).join(Bag).where(Bag.dataset_id == dataset_id_)
        ).one()
    )


def _never() -> bool:
    return False


def evaluate(
    dataset: str,
    planners: Sequence[PlannerSpec],
    *,
    engine: Engine,
    home: Path,
    jobs: int = 1,
    executor: Executor | None = None,
    chunk: int = CHUNK,
    progress: Callable[[str, int, int], None] | None = None,
    on_stored: Callable[[int], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> list[EvalOutcome]:
    """Score every scenario of ``dataset`` with each planner; returns one outcome per planner.

    ``executor`` defaults to a local pool of ``jobs`` processes (closed at the end; one passed
    in is the caller's to close). ``progress(name, done,
    total)`` follows each planner; ``on_stored(n)`` gets the number of new scores after each
    stored chunk; ``should_stop()`` is polled between chunks (a cancel), after which the
    outcome says ``stopped`` and what was stored stays stored.
    """
    if executor is None:
        owned = make_executor(workers=jobs)
        try:
            return evaluate(
                dataset,
                planners,
                engine=engine,
                home=home,
                executor=owned,
                chunk=chunk,
                progress=progress,
                on_stored=on_stored,
                should_stop=should_stop,
            )
        finally:
            owned.close()
    stop = should_stop or _never
    outcomes = []
    with Session(engine) as session:
        try:
            ds_id = dataset_id(session, dataset)
        except LookupError as exc:
            raise EvaluateError(str(exc)) from exc
    for spec in planners:
        if stop():
            break
        planner = make_planner(spec.name, dict(spec.overrides), spec.config_file)
        # A learned planner (server.learn) built without a checkpoint parameter moves to the
        # newest checkpoint of this dataset; duck-typed, as eval sits below learn.
        bind = getattr(planner, "bind_to_dataset", None)
        if bind is not None:
            planner = bind(engine, ds_id)
        info = getattr(planner, "checkpoint_info", None)
        used: dict[str, Any] | None = None if info is None else info.to_dict()
        t_start = time.perf_counter()
        with Session(engine) as session:
            pc = planner_config_row(session, spec.name, planner.config)
            pc_id = pc.id
            assert pc_id is not None
            done_ids = select(Score.scenario_id).where(Score.planner_config_id == pc_id)
            rows = session.exec(
                select_columns(
                    Scenario.id,
                    Scenario.odom_index,
                    Scenario.goal_index,
                    Bag.arrays_dir,
                    Bag.history_s,
                )
                .join(Bag)
                .where(Bag.dataset_id == ds_id, col(Scenario.id).not_in(done_ids))
                .order_by(col(Scenario.bag_id), col(Scenario.k))
            ).all()
            n_all = count_scenarios(session, ds_id)
        works: list[_Work] = []
        by_bag: dict[tuple[str, float], list[tuple[int, int, int]]] = {}
        for sid, i, j, adir, hist in rows:
            by_bag.setdefault((adir, hist), []).append((sid, i, j))
        cfg = config_dict(planner.config)
        for (adir, hist), items in by_bag.items():
            for k in range(0, len(items), chunk):
                works.append(
                    _Work(str(home / adir), hist, tuple(items[k : k + chunk]), spec.name, cfg)
                )
        n_done = 0
        total = len(rows)
        if progress is not None:
            progress(spec.name, 0, total)
        for res in executor.map_unordered(_run_work, works, stop):
            n_new = store_scores(engine, pc_id, res)
            n_done += len(res)
            if on_stored is not None:
                on_stored(n_new)
            if progress is not None:
                progress(spec.name, n_done, total)
        outcomes.append(
            EvalOutcome(
                spec.name,
                pc_id,
                n_done,
                n_all - total,
                time.perf_counter() - t_start,
                stopped=n_done < total,
                checkpoint=used,
            )
        )
    return outcomes
