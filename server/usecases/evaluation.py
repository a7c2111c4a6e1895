"""Batch evaluation of planners on a dataset, its summaries, and scoring a path planned
elsewhere (``sidewalk evaluate``, ``sidewalk score``, the demo, evaluate jobs)."""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy.engine import Engine
from sqlmodel import Session

from server.eval.evaluate import EvalOutcome, PlannerSpec
from server.eval.results import ScoreRow, SummaryTable
from server.usecases.errors import InvalidInput, Unavailable
from server.usecases.jsonable import finite, finite_dict


@dataclass
class EvaluationRun:
    """What an evaluation did and the summary of every planner config it ran."""

    dataset: str
    outcomes: list[EvalOutcome]
    rows: list[ScoreRow]
    tables: list[SummaryTable]
    elapsed_s: float
    executor: str


def evaluate_dataset(
    engine: Engine,
    dataset: str,
    specs: Sequence[PlannerSpec],
    *,
    jobs: int = 1,
    scheduler: str | None = None,
    chunk: int | None = None,
    progress: Callable[[str, int, int], None] | None = None,
    on_stored: Callable[[int], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    eps_m: float | None = None,
    deviation_m: float | None = None,
    summarise: bool = True,
    home: Path | None = None,
) -> EvaluationRun:
    """Score every scenario of ``dataset`` with each spec (resumable), then summarise
    (``rows`` and ``tables`` stay empty with ``summarise`` False).

    Runs on ``jobs`` local processes or the Dask cluster at ``scheduler``. ``NotFound`` for an
    unknown dataset, ``InvalidInput`` for a planner that cannot be built, ``Unavailable`` when
    the executor breaks (a worker killed, the cluster unreachable): the same request may then
    succeed later, and what was stored stays stored.
    """
    from server.eval.evaluate import CHUNK, EvaluateError, evaluate
    from server.eval.executors import ExecutorError, make_executor
    from server.eval.results import load_scores, summary_table
    from server.settings import get_settings
    from server.usecases.datasets import find_dataset
    from server.usecases.planning import build_spec

    settings = get_settings()
    with Session(engine) as session:
        find_dataset(session, dataset)
    for spec in specs:  # refuse a bad planner before any work starts
        build_spec(spec, loc=("planners", spec.name))
    t0 = time.perf_counter()
    try:
        executor = make_executor(workers=jobs, scheduler=scheduler)
    except ValueError as exc:
        raise InvalidInput(str(exc)) from exc
    except ExecutorError as exc:
        raise Unavailable(str(exc)) from exc
    try:
        outcomes = evaluate(
            dataset,
            specs,
            engine=engine,
            home=home or settings.home,
            executor=executor,
            chunk=chunk or CHUNK,
            progress=progress,
            on_stored=on_stored,
            should_stop=should_stop,
        )
    except EvaluateError as exc:
        raise InvalidInput(str(exc)) from exc
    except ExecutorError as exc:
        raise Unavailable(str(exc)) from exc
    finally:
        executor.close()
    rows: list[ScoreRow] = []
    tables: list[SummaryTable] = []
    if summarise:
        eps = settings.eps_m if eps_m is None else eps_m
        deviation = settings.deviation_m if deviation_m is None else deviation_m
        rows = load_scores(engine, dataset, [o.planner_config_id for o in outcomes])
        tables = [
            summary_table(rows, o.planner_config_id, eps=eps, deviation=deviation) for o in outcomes
        ]
    return EvaluationRun(
        dataset, outcomes, rows, tables, time.perf_counter() - t0, str(executor.name)
    )


def summary_json(tables: Sequence[SummaryTable]) -> list[dict[str, Any]]:
    """The summaries as ``sidewalk evaluate --json`` prints them (NaN and inf as null)."""
    return [
        {
            "planner": t.planner,
            "planner_config_id": t.planner_config_id,
            "synthetic": t.synthetic,
            "total": finite_dict(asdict(t.total)),
            "per_bag": {b: finite_dict(asdict(s)) for b, s in t.per_bag.items()},
            "per_tag": {k: finite_dict(asdict(s)) for k, s in t.per_tag.items()},
            "per_situation": {k: finite_dict(asdict(s)) for k, s in t.per_situation.items()},
        }
        for t in tables
    ]


def run_json(run: EvaluationRun) -> dict[str, Any]:
    """The ``sidewalk evaluate --json`` contract."""
    return {
        "dataset": run.dataset,
        "elapsed_s": run.elapsed_s,
        "runs": [
            {
                "planner": o.planner,
                "planner_config_id": o.planner_config_id,
                "scored": o.n_scored,
                "already_scored": o.n_already,
            }
            for o in run.outcomes
        ],
        "summary": summary_json(run.tables),
    }


def check_path(data: Any, source: str) -> np.ndarray:
    """``data`` as a non-empty, finite (N, 2) path; ``InvalidInput`` naming ``source``."""
    try:
        xy = np.asarray(data, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidInput(f"{source}: expected [[x, y], ...] numbers ({exc})") from exc
    if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] == 0:
        raise InvalidInput(
            f"{source}: expected a non-empty [[x, y], ...] array, got shape {list(xy.shape)}"
        )
    if not np.isfinite(xy).all():
        raise InvalidInput(f"{source}: path contains NaN or infinite values")
    return xy


def score_path(
    engine: Engine, scenario_id: int, path_robot: np.ndarray, *, eps_m: float | None = None
) -> dict[str, Any]:
    """Score a path planned elsewhere (robot frame at t) against the scenario's
    demonstration: the ``sidewalk score`` contract (hausdorff, frechet, ade, fde, compliant,
    eps). Only ``hausdorff`` is the paper's metric."""
    from server.eval.evaluate import score_path as score
    from server.settings import get_settings
    from server.usecases.scenarios import load_scenario

    eps = get_settings().eps_m if eps_m is None else eps_m
    sc = load_scenario(engine, scenario_id, with_scans=False)
    s = score(path_robot, sc.demo_robot)
    h = s["hausdorff"]
    return {
        "scenario": scenario_id,
        **{k: finite(v) for k, v in s.items()},
        "compliant": h is not None and h <= eps,
        "eps": eps,
    }
