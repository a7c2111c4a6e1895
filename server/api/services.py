"""Query and compute logic behind the routes (plain functions over the existing modules)."""

from __future__ import annotations

import json
import math
import tempfile
import threading
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy.engine import Engine
from sqlmodel import Session, col, func, select

from server.api.errors import ApiError, invalid, not_found
from server.db.models import Bag, BagLabel, Dataset, PlannerConfig, Scenario, ScenarioLabel, Score
from server.eval.compliance import ComplianceSummary, cdf, default_thresholds
from server.eval.results import ScoreRow

EPS_M = 1.0
BEV_LAYERS = ("costmap", "people", "lidar")
_plot_lock = threading.Lock()  # matplotlib's pyplot state is not thread-safe


def finite(v: float | None) -> float | None:
    """JSON has no infinity: a failed plan's Hausdorff (inf) becomes null."""
    return None if v is None or not math.isfinite(v) else float(v)


# ------------------------------------------------------------------------------ datasets
def _dataset_dict(session: Session, ds: Dataset) -> dict[str, Any]:
    n_bags = session.exec(select(func.count(col(Bag.id))).where(Bag.dataset_id == ds.id)).one()
    n_syn = session.exec(
        select(func.count(col(Bag.id))).where(Bag.dataset_id == ds.id, col(Bag.synthetic))
    ).one()
    n_sc = session.exec(
        select(func.count(col(Scenario.id))).join(Bag).where(Bag.dataset_id == ds.id)
    ).one()
    return {
        "id": ds.id,
        "name": ds.name,
        "n_bags": n_bags,
        "n_scenarios": n_sc,
        "synthetic": bool(n_syn),
        "created_at": ds.created_at,
    }


def list_datasets(session: Session) -> list[dict[str, Any]]:
    rows = session.exec(select(Dataset).order_by(col(Dataset.id))).all()
    return [_dataset_dict(session, ds) for ds in rows]


def get_dataset(session: Session, dataset_id: int) -> dict[str, Any]:
    ds = session.get(Dataset, dataset_id)
    if ds is None:
        raise not_found(f"no dataset with id {dataset_id}")
    return _dataset_dict(session, ds)


def dataset_by_name(session: Session, name: str) -> Dataset:
    """The dataset called ``name``, or a 404 that lists the known ones."""
    from server.data.queries import dataset_id

    try:
        ds = session.get(Dataset, dataset_id(session, name))
    except LookupError as exc:
        raise not_found(str(exc)) from exc
    assert ds is not None
    return ds


# ---------------------------------------------------------------------------------- bags
def _bag_dict(session: Session, bag: Bag, dataset: str) -> dict[str, Any]:
    n_sc = session.exec(select(func.count(col(Scenario.id))).where(Scenario.bag_id == bag.id)).one()
    labels = session.exec(
        select(BagLabel).where(BagLabel.bag_id == bag.id).order_by(col(BagLabel.t_start_s))
    ).all()
    return {
        "id": bag.id,
        "dataset_id": bag.dataset_id,
        "dataset": dataset,
        "file_name": bag.file_name,
        "robot": bag.robot,
        "has_lidar": bag.has_lidar,
        "synthetic": bag.synthetic,
        "duration_s": bag.duration_s,
        "tags": list(bag.tags),
        "warnings": list(bag.warnings),
        "n_scenarios": n_sc,
        "situations": [
            {"label": b.label, "t_start_s": b.t_start_s, "t_end_s": b.t_end_s} for b in labels
        ],
    }


def list_bags(session: Session, dataset: str | None = None) -> list[dict[str, Any]]:
    q = select(Bag, Dataset.name).join(Dataset).order_by(col(Bag.id))
    if dataset is not None:
        q = q.where(Bag.dataset_id == dataset_by_name(session, dataset).id)
    return [_bag_dict(session, b, name) for b, name in session.exec(q).all()]


def get_bag(session: Session, bag_id: int) -> dict[str, Any]:
    bag = session.get(Bag, bag_id)
    if bag is None:
        raise not_found(f"no bag with id {bag_id}")
    ds = session.get(Dataset, bag.dataset_id)
    assert ds is not None
    return _bag_dict(session, bag, ds.name)


# ----------------------------------------------------------------------------- scenarios
def newest_config_id(session: Session, planner: str) -> int | None:
    """The newest config of ``planner`` that has scores (None when it has none)."""
    return session.exec(
        select(PlannerConfig.id)
        .where(
            PlannerConfig.planner == planner,
            col(PlannerConfig.id).in_(select(Score.planner_config_id).distinct()),
        )
        .order_by(col(PlannerConfig.created_at).desc(), col(PlannerConfig.id).desc())
    ).first()


def _scenario_dict(row: Scenario, bag: Bag, dataset: str) -> dict[str, Any]:
    return {
        "id": row.id,
        "bag_id": bag.id,
        "bag": bag.file_name,
        "dataset": dataset,
        "robot": bag.robot,
        "t": row.t_s,
        "pose_odom": [row.x_odom, row.y_odom, row.yaw_odom],
        "goal_odom": [row.goal_x_odom, row.goal_y_odom],
        "goal_robot": [row.goal_x_robot, row.goal_y_robot],
        "has_lidar": bag.has_lidar,
        "labels": list(row.labels),
        "synthetic": bag.synthetic,
    }


def list_scenarios(
    session: Session,
    *,
    dataset: str | None = None,
    bag_id: int | None = None,
    label: str | None = None,
    robot: str | None = None,
    planner: str | None = None,
    hausdorff_min: float | None = None,
    hausdorff_max: float | None = None,
    compliant: bool | None = None,
    limit: int = 50,
    offset: int = 0,
) -> tuple[list[dict[str, Any]], int]:
    """Filtered, paginated scenarios and the total count before pagination."""
    score_filters = hausdorff_min is not None or hausdorff_max is not None or compliant is not None
    if score_filters and planner is None:
        raise invalid(
            "hausdorff_min, hausdorff_max and compliant filter by a planner's scores: "
            "add planner=NAME",
            detail=[{"loc": ["query", "planner"], "msg": "required with score filters"}],
        )
    q = (
        select(Scenario, Bag, Dataset.name)
        .join(Bag, col(Scenario.bag_id) == col(Bag.id))
        .join(Dataset, col(Bag.dataset_id) == col(Dataset.id))
    )
    if dataset is not None:
        q = q.where(Bag.dataset_id == dataset_by_name(session, dataset).id)
    if bag_id is not None:
        q = q.where(Scenario.bag_id == bag_id)
    if robot is not None:
        q = q.where(Bag.robot == robot)
    if label is not None:
        q = q.where(
            col(Scenario.id).in_(
                select(ScenarioLabel.scenario_id).where(ScenarioLabel.label == label)
            )
        )
    if planner is not None:
        pc_id = newest_config_id(session, planner)
        if pc_id is None:
            return [], 0
        q = q.add_columns(Score.hausdorff).join(
            Score, (Score.scenario_id == Scenario.id) & (Score.planner_config_id == pc_id)
        )
        if hausdorff_min is not None:
            q = q.where(Score.hausdorff >= hausdorff_min)
        if hausdorff_max is not None:
            q = q.where(Score.hausdorff <= hausdorff_max)
        if compliant is True:
            q = q.where(Score.hausdorff <= EPS_M)
        elif compliant is False:
            q = q.where(Score.hausdorff > EPS_M)
    total = session.exec(select(func.count()).select_from(q.subquery())).one()
    q = q.order_by(col(Bag.id), col(Scenario.k)).offset(offset).limit(limit)
    items = []
    for row in session.exec(q).all():
        d = _scenario_dict(row[0], row[1], row[2])
        if planner is not None:
            d["hausdorff"] = finite(row[3])
        items.append(d)
    return items, total


def get_scenario(session: Session, engine: Engine, scenario_id: int) -> dict[str, Any]:
    from server.data.queries import load_scenario

    found = session.exec(
        select(Scenario, Bag, Dataset.name)
        .join(Bag, col(Scenario.bag_id) == col(Bag.id))
        .join(Dataset, col(Bag.dataset_id) == col(Dataset.id))
        .where(Scenario.id == scenario_id)
    ).first()
    if found is None:
        raise not_found(f"no scenario with id {scenario_id}")
    d = _scenario_dict(*found)
    sc = load_scenario(engine, scenario_id, with_scans=False)
    d["demo_robot"] = np.asarray(sc.demo_robot).round(4).tolist()
    scores = session.exec(
        select(Score, PlannerConfig)
        .join(PlannerConfig)
        .where(Score.scenario_id == scenario_id)
        .order_by(col(PlannerConfig.planner), col(PlannerConfig.id))
    ).all()
    d["scores"] = [
        {
            "planner": pc.planner,
            "planner_config_id": pc.id,
            "config_hash": pc.config_hash,
            "hausdorff": finite(s.hausdorff),
            "frechet": finite(s.frechet),
            "ade": finite(s.ade),
            "fde": finite(s.fde),
            "compliant": s.hausdorff <= EPS_M,
            "duration_s": s.duration_s,
        }
        for s, pc in scores
    ]
    return d


# ------------------------------------------------------------------------------ planners
def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value, default=str))


def list_planners() -> list[dict[str, Any]]:
    from server.planners.registry import available_planners, parameter_table

    return [
        {
            "name": name,
            "doc": (cls.__doc__ or "").strip(),
            "parameters": [{**p, "default": _jsonable(p["default"])} for p in parameter_table(cls)],
        }
        for name, cls in available_planners().items()
    ]


def _check_types(cls: type, name: str, params: dict[str, Any]) -> None:
    """JSON values must fit the parameter's type (strings are coerced by the registry)."""
    from server.planners.registry import flat_params, parameter_table

    kinds = {p["name"]: p["type"] for p in parameter_table(cls)}
    for key, value in flat_params(params).items():
        kind = kinds.get(key)
        if kind is None or isinstance(value, str):
            continue  # unknown keys are reported by make_planner
        ok = {
            "bool": isinstance(value, bool),
            "int": isinstance(value, int) and not isinstance(value, bool),
            "float": isinstance(value, int | float) and not isinstance(value, bool),
        }.get(kind, True)
        if not ok:
            raise invalid(
                f"planner '{name}': parameter '{key}' must be {kind}, got {value!r}",
                detail=[{"loc": ["body", "parameters", key], "msg": f"must be {kind}"}],
            )


def build_planner(name: str, params: dict[str, Any] | None = None) -> Any:
    """The planner, or 404 (unknown name) / 422 (bad parameter, named in the message)."""
    from server.planners.registry import PlannerError, available_planners, make_planner

    planners = available_planners()
    if name not in planners:
        raise not_found(f"unknown planner '{name}' (available: {', '.join(planners)})")
    _check_types(planners[name], name, params or {})
    from server.learn.checkpoints import CheckpointError

    try:
        return make_planner(name, params or {})
    except PlannerError as exc:
        raise invalid(str(exc), detail=[{"loc": ["body", "parameters"], "msg": str(exc)}]) from exc
    except CheckpointError as exc:  # bc / hybrid without a usable checkpoint
        raise invalid(
            f"parameters.checkpoint: {exc}",
            detail=[{"loc": ["body", "parameters", "checkpoint"], "msg": str(exc)}],
        ) from exc


def _load(engine: Engine, scenario_id: int, *, with_scans: bool = True) -> Any:
    from server.data.queries import load_scenario

    try:
        return load_scenario(engine, scenario_id, with_scans=with_scans)
    except LookupError as exc:
        raise not_found(str(exc)) from exc


def plan(engine: Engine, name: str, scenario_id: int, params: dict[str, Any]) -> dict[str, Any]:
    """Run one planner on one scenario now (nothing stored) and score it."""
    from server.eval.evaluate import score_path
    from server.planners.base import config_hash

    planner = build_planner(name, params)
    sc = _load(engine, scenario_id)
    result = planner.plan(sc)
    h = float(score_path(result.path_robot, sc.demo_robot)["hausdorff"])  # type: ignore[arg-type]
    return {
        "scenario_id": scenario_id,
        "planner": name,
        "config_hash": config_hash(name, planner.config),
        "path_robot": np.asarray(result.path_robot, dtype=float).round(4).tolist(),
        "hausdorff": finite(h),
        "duration_s": result.duration_s,
        "compliant": h <= EPS_M,
        "failed": len(result.path_robot) == 0,
        "synthetic": sc.synthetic,
    }


def bev_png(
    engine: Engine, scenario_id: int, planners: Sequence[str], layers: Sequence[str]
) -> bytes:
    """The bird's-eye view PNG with the chosen planners run now and only the chosen layers."""
    from server.eval.bev import render_bev
    from server.eval.evaluate import score_path

    bad = [layer for layer in layers if layer not in BEV_LAYERS]
    if bad:
        raise invalid(
            f"unknown layer(s) {', '.join(bad)} (layers: {', '.join(BEV_LAYERS)})",
            detail=[{"loc": ["query", "layers"], "msg": f"unknown: {bad}"}],
        )
    built = {name: build_planner(name) for name in planners}
    sc = _load(engine, scenario_id, with_scans=True)
    plans, scores = {}, {}
    for name, planner in built.items():
        result = planner.plan(sc)
        scores[name] = float(score_path(result.path_robot, sc.demo_robot)["hausdorff"])  # type: ignore[arg-type]
        plans[name] = replace(
            result, layers={k: v for k, v in result.layers.items() if k in layers}
        )
    if "lidar" not in layers:
        sc = replace(sc, scans_robot=())
    with tempfile.TemporaryDirectory() as tmp, _plot_lock:
        out = render_bev(sc, plans, Path(tmp) / "bev.png", scores=scores)
        return out.read_bytes()


# ------------------------------------------------------------------------------- results
def scores_of(
    session: Session, engine: Engine, dataset: str, planners: Sequence[str] | None = None
) -> list[ScoreRow]:
    from server.eval.results import load_scores

    dataset_by_name(session, dataset)
    rows = load_scores(engine, dataset)
    if planners:
        rows = [r for r in rows if r.planner in planners]
    return rows


def summary_dict(s: ComplianceSummary) -> dict[str, Any]:
    return {
        "n": s.n,
        "pct_compliant": finite(s.pct_compliant),
        "pct_deviation": finite(s.pct_deviation),
        "median": finite(s.median),
        "p90": finite(s.p90),
        "eps": s.eps,
        "deviation": s.deviation,
    }


def cdf_series(rows: Sequence[ScoreRow], dataset: str) -> dict[str, Any]:
    from server.eval.report import group_by_curve

    thresholds = default_thresholds(10.0, 0.05)
    series = [
        {
            "label": label,
            "planner": rs[0].planner,
            "planner_config_id": rs[0].planner_config_id,
            "n": len(rs),
            "pct": [finite(v) for v in cdf([r.hausdorff for r in rs], thresholds)],
        }
        for label, rs in group_by_curve(rows).items()
    ]
    return {
        "dataset": dataset,
        "synthetic": any(r.synthetic for r in rows),
        "thresholds": thresholds.tolist(),
        "series": series,
    }


def compliance(rows: Sequence[ScoreRow], dataset: str) -> dict[str, Any]:
    from server.eval.report import curve_label
    from server.eval.results import summary_table

    data = []
    for pc_id in dict.fromkeys(r.planner_config_id for r in rows):
        t = summary_table(list(rows), pc_id)
        first = next(r for r in rows if r.planner_config_id == pc_id)
        data.append(
            {
                "label": curve_label(first, rows),
                "planner": t.planner,
                "planner_config_id": pc_id,
                "synthetic": t.synthetic,
                "total": summary_dict(t.total),
                "per_tag": {k: summary_dict(v) for k, v in t.per_tag.items()},
                "per_situation": {k: summary_dict(v) for k, v in t.per_situation.items()},
            }
        )
    return {"dataset": dataset, "synthetic": any(r.synthetic for r in rows), "data": data}


def export_csv(rows: Sequence[ScoreRow]) -> str:
    from server.eval.report import scores_csv_text

    return scores_csv_text(rows)


def export_parquet(rows: Sequence[ScoreRow], dataset: str) -> bytes:
    from server.eval.report import scores_parquet_bytes

    meta = {"dataset": dataset, "synthetic": any(r.synthetic for r in rows), "eps_m": EPS_M}
    return scores_parquet_bytes(rows, meta)


def require_rows(rows: Sequence[ScoreRow], dataset: str) -> None:
    if not rows:
        raise ApiError(
            404,
            f"dataset '{dataset}' has no scores for these planners: run "
            f"`sidewalk evaluate --dataset {dataset}` first",
        )


@contextmanager
def job_request_errors() -> Iterator[None]:
    """A job that cannot be queued: 422 (bad request) or 429 (queue full, retry later)."""
    from server.jobs import store

    try:
        yield
    except store.JobError as exc:
        raise ApiError(422, str(exc)) from exc
    except store.QueueFullError as exc:
        raise ApiError(429, str(exc), headers={"Retry-After": "30"}) from exc
