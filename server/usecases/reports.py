"""Results of stored scores: the report files, the CDF, the compliance table, exports.

ε (compliant: Hausdorff <= ε) and the significant-deviation threshold default to the
settings (``SIDEWALK_EPS_M``, ``SIDEWALK_DEVIATION_M``: 1 m and 3 m, the paper's).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from sqlalchemy.engine import Engine
from sqlmodel import Session

from server.eval.compliance import ComplianceSummary
from server.eval.learning_report import LearningReport
from server.eval.report import ReportFiles
from server.eval.results import ScoreRow
from server.usecases.errors import InvalidInput, NotFound
from server.usecases.jsonable import finite


def thresholds(eps_m: float | None, deviation_m: float | None) -> tuple[float, float]:
    """(ε, deviation) in metres: the given ones, else the settings'."""
    from server.settings import get_settings

    s = get_settings()
    eps = s.eps_m if eps_m is None else eps_m
    deviation = s.deviation_m if deviation_m is None else deviation_m
    if not eps > 0 or not deviation > 0:
        raise InvalidInput(f"--eps and --deviation must be > 0 m (got {eps:g}, {deviation:g})")
    return eps, deviation


def scores_of(
    engine: Engine, dataset: str, planners: Sequence[str] | None = None
) -> list[ScoreRow]:
    """The dataset's stored scores, optionally of some planners only; ``NotFound`` for an
    unknown dataset or one with no scores for these planners."""
    from server.eval.results import load_scores
    from server.usecases.datasets import find_dataset

    with Session(engine) as session:
        find_dataset(session, dataset)
    rows = load_scores(engine, dataset)
    if planners:
        rows = [r for r in rows if r.planner in planners]
    if not rows:
        which = f" for {', '.join(planners)}" if planners else ""
        raise NotFound(
            f"dataset '{dataset}' has no scores yet{which}: run "
            f"`sidewalk evaluate --dataset {dataset}` first"
        )
    return rows


def write_dataset_report(
    engine: Engine,
    dataset: str,
    out_dir: Path,
    *,
    planners: Sequence[str] | None = None,
    eps_m: float | None = None,
    deviation_m: float | None = None,
) -> ReportFiles:
    """The case-study report of ``dataset`` in ``out_dir``: the CDF figure, summary tables,
    per-scenario CSV and Parquet; labelled SYNTHETIC when the data is."""
    from server.eval.report import write_report

    eps, deviation = thresholds(eps_m, deviation_m)
    rows = scores_of(engine, dataset, planners)
    return write_report(rows, dataset, out_dir, eps=eps, deviation=deviation)


def write_learning_figure(
    engine: Engine,
    dataset: str,
    ood_dataset: str | None,
    out_dir: Path,
    *,
    split: str = "default",
    eps_m: float | None = None,
    deviation_m: float | None = None,
) -> LearningReport:
    """The paper's second figure: move_base, bc and hybrid on the split's test bags and on
    the out-of-distribution dataset, side by side."""
    from server.eval.learning_report import write_learning_report

    eps, deviation = thresholds(eps_m, deviation_m)
    try:
        return write_learning_report(
            engine, dataset, ood_dataset, out_dir, split=split, eps=eps, deviation=deviation
        )
    except ValueError as exc:
        raise InvalidInput(str(exc)) from exc


def summary_dict(s: ComplianceSummary) -> dict[str, Any]:
    """One compliance summary as JSON (NaN as null)."""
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
    """The paper's curve: % of scenarios with Hausdorff <= each threshold, per planner config."""
    from server.eval.compliance import cdf, default_thresholds
    from server.eval.report import group_by_curve

    grid = default_thresholds(10.0, 0.05)
    series = [
        {
            "label": label,
            "planner": rs[0].planner,
            "planner_config_id": rs[0].planner_config_id,
            "n": len(rs),
            "pct": [finite(v) for v in cdf([r.hausdorff for r in rs], grid)],
        }
        for label, rs in group_by_curve(rows).items()
    ]
    return {
        "dataset": dataset,
        "synthetic": any(r.synthetic for r in rows),
        "thresholds": grid.tolist(),
        "series": series,
    }


def compliance(
    rows: Sequence[ScoreRow],
    dataset: str,
    *,
    eps_m: float | None = None,
    deviation_m: float | None = None,
) -> dict[str, Any]:
    """Per planner config: n, % <= ε, % > deviation, median, p90; per tag and situation."""
    from server.eval.report import curve_label
    from server.eval.results import summary_table

    eps, deviation = thresholds(eps_m, deviation_m)
    data = []
    for pc_id in dict.fromkeys(r.planner_config_id for r in rows):
        t = summary_table(list(rows), pc_id, eps=eps, deviation=deviation)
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
    """One row per (scenario, planner config), as the report's ``scores.csv``."""
    from server.eval.report import scores_csv_text

    return scores_csv_text(rows)


def export_parquet(rows: Sequence[ScoreRow], dataset: str) -> bytes:
    """As :func:`export_csv`, in Parquet; the schema metadata says whether SYNTHETIC."""
    from server.eval.report import scores_parquet_bytes

    eps, deviation = thresholds(None, None)
    meta = {
        "dataset": dataset,
        "synthetic": any(r.synthetic for r in rows),
        "eps_m": eps,
        "deviation_m": deviation,
    }
    return scores_parquet_bytes(rows, meta)
