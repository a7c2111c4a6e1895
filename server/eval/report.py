"""The case-study report: the paper's CDF figure, compliance tables and per-scenario exports.

``write_report`` writes into one folder:

    cdf.png, cdf.svg     % of scenarios with Hausdorff <= threshold, one curve per planner config
    summary.csv, summary.md   per planner: n, % <= eps, % > deviation, median, p90; then per tag
    scores.csv, scores.parquet   one row per (scenario, planner config)
    README.txt           what the files are, and whether the data is SYNTHETIC

Synthetic data is labelled in the figure title, the tables, a ``synthetic`` column and the
Parquet schema metadata.
"""

from __future__ import annotations

import csv
import io
import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from server.eval.compliance import (
    DEFAULT_DEVIATION_M,
    DEFAULT_EPS_M,
    ComplianceSummary,
    breakdown,
    cdf,
    default_thresholds,
    summarise,
)
from server.eval.results import ScoreRow

SCORE_COLUMNS = (
    "scenario_id",
    "bag",
    "t_s",
    "planner",
    "planner_config_id",
    "hausdorff",
    "frechet",
    "ade",
    "fde",
    "duration_s",
    "tags",
    "situations",
    "synthetic",
)


@dataclass(frozen=True)
class ReportFiles:
    """Paths written by ``write_report``."""

    folder: Path
    files: tuple[Path, ...]
    synthetic: bool


def curve_label(row: ScoreRow, rows: Sequence[ScoreRow]) -> str:
    """Planner name, with the config id when one planner has several configs."""
    ids = {r.planner_config_id for r in rows if r.planner == row.planner}
    return row.planner if len(ids) == 1 else f"{row.planner}#{row.planner_config_id}"


def curve_labels(rows: Sequence[ScoreRow]) -> dict[int, str]:
    """:func:`curve_label` of every planner config in ``rows``, in one pass (calling it per
    row is quadratic: 10⁵ rows took minutes)."""
    configs: dict[str, set[int]] = {}
    for r in rows:
        configs.setdefault(r.planner, set()).add(r.planner_config_id)
    return {
        pc: planner if len(ids) == 1 else f"{planner}#{pc}"
        for planner, ids in configs.items()
        for pc in ids
    }


def group_by_curve(rows: Sequence[ScoreRow]) -> dict[str, list[ScoreRow]]:
    labels = curve_labels(rows)
    out: dict[str, list[ScoreRow]] = {}
    for r in rows:
        out.setdefault(labels[r.planner_config_id], []).append(r)
    return out


def score_columns(rows: Sequence[ScoreRow]) -> dict[str, list[Any]]:
    """One list per ``SCORE_COLUMNS`` entry: the per-scenario export (report and API)."""
    cols: dict[str, list[Any]] = {c: [] for c in SCORE_COLUMNS}
    labels = curve_labels(rows)
    for r in rows:
        for c in SCORE_COLUMNS:
            if c == "planner":
                cols[c].append(labels[r.planner_config_id])
            elif c in ("tags", "situations"):
                cols[c].append(list(getattr(r, c)))
            else:
                cols[c].append(getattr(r, c))
    return cols


def scores_csv_text(rows: Sequence[ScoreRow]) -> str:
    """The export as CSV; tags and situations are ';'-separated."""
    cols = score_columns(rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(SCORE_COLUMNS)
    for i in range(len(rows)):
        w.writerow(
            [
                ";".join(cols[c][i]) if c in ("tags", "situations") else cols[c][i]
                for c in SCORE_COLUMNS
            ]
        )
    return buf.getvalue()


def scores_parquet_bytes(rows: Sequence[ScoreRow], meta: dict[str, Any]) -> bytes:
    """The export as Parquet, ``meta`` stored as the schema's ``sidewalk`` metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pa.table(score_columns(rows)).replace_schema_metadata({"sidewalk": json.dumps(meta)})
    buf = io.BytesIO()
    pq.write_table(table, buf)
    return buf.getvalue()


def plot_cdf(
    groups: dict[str, list[ScoreRow]],
    title: str,
    paths: Sequence[Path],
    *,
    eps: float,
    deviation: float,
) -> None:
    """The paper's Fig. 3: % of scenarios vs Hausdorff threshold."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    thresholds = default_thresholds(10.0, 0.05)
    fig, ax = plt.subplots(figsize=(6.4, 4.4), dpi=120)
    for label, rows in groups.items():
        ax.plot(
            thresholds,
            cdf([r.hausdorff for r in rows], thresholds),
            label=f"{label} (n={len(rows)})",
        )
    ax.axvline(eps, color="0.5", ls="--", lw=0.8)
    ax.axvline(deviation, color="0.5", ls=":", lw=0.8)
    ax.set_xlabel("Hausdorff distance threshold [m]")
    ax.set_ylabel("% of scenarios")
    ax.set_xlim(0, 10)
    ax.set_ylim(0, 100)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    for p in paths:
        fig.savefig(p, metadata={"Title": title} if p.suffix == ".svg" else None)
    plt.close(fig)


def _fmt(v: float) -> str:
    return "" if v != v else f"{v:.2f}"


def _summary_rows(
    groups: dict[str, list[ScoreRow]], eps: float, deviation: float
) -> list[list[str]]:
    rows: list[list[str]] = []
    for label, rs in groups.items():
        d = [r.hausdorff for r in rs]
        blocks: list[tuple[str, str, ComplianceSummary]] = [
            ("all", "", summarise(d, eps=eps, deviation=deviation))
        ]
        blocks += [
            ("tag", k, s)
            for k, s in breakdown(d, [r.tags for r in rs], eps=eps, deviation=deviation).items()
        ]
        blocks += [
            ("situation", k, s)
            for k, s in breakdown(
                d, [r.situations for r in rs], eps=eps, deviation=deviation
            ).items()
        ]
        for kind, key, s in blocks:
            rows.append(
                [
                    label,
                    kind,
                    key,
                    str(s.n),
                    _fmt(s.pct_compliant),
                    _fmt(s.pct_deviation),
                    _fmt(s.median),
                    _fmt(s.p90),
                ]
            )
    return rows


def write_report(
    rows: Sequence[ScoreRow],
    dataset: str,
    out_dir: Path,
    *,
    eps: float = DEFAULT_EPS_M,
    deviation: float = DEFAULT_DEVIATION_M,
) -> ReportFiles:
    """Write the figure, tables and exports of ``rows`` into ``out_dir`` (created)."""
    if not rows:
        msg = (
            f"dataset '{dataset}' has no scores yet: "
            f"run `sidewalk evaluate --dataset {dataset}` first"
        )
        raise ValueError(msg)
    out_dir.mkdir(parents=True, exist_ok=True)
    synthetic = any(r.synthetic for r in rows)
    syn = " — SYNTHETIC data" if synthetic else ""
    groups = group_by_curve(rows)
    title = f"Hausdorff CDF on '{dataset}'{syn}"
    cdf_png, cdf_svg = out_dir / "cdf.png", out_dir / "cdf.svg"
    plot_cdf(groups, title, [cdf_png, cdf_svg], eps=eps, deviation=deviation)

    header = [
        "planner",
        "group",
        "label",
        "scenarios",
        f"pct_le_{eps:g}m",
        f"pct_gt_{deviation:g}m",
        "median_m",
        "p90_m",
    ]
    table = _summary_rows(groups, eps, deviation)
    summary_csv = out_dir / "summary.csv"
    with summary_csv.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow([*header, "synthetic"])
        w.writerows([*r, str(synthetic).lower()] for r in table)
    summary_md = out_dir / "summary.md"
    lines = [
        f"# Compliance on '{dataset}'{syn}",
        "",
        f"Hausdorff distance to the human demonstration; compliant ≤ {eps:g} m, "
        f"significant deviation > {deviation:g} m.",
        "",
        "| " + " | ".join(header) + " |",
        "|" + "---|" * len(header),
    ]
    lines += ["| " + " | ".join(r) + " |" for r in table]
    summary_md.write_text("\n".join(lines) + "\n")

    scores_csv = out_dir / "scores.csv"
    scores_csv.write_text(scores_csv_text(rows))
    scores_parquet = out_dir / "scores.parquet"
    scores_parquet.write_bytes(
        scores_parquet_bytes(
            rows,
            {"dataset": dataset, "synthetic": synthetic, "eps_m": eps, "deviation_m": deviation},
        )
    )
    readme = out_dir / "README.txt"
    readme.write_text(
        f"Sidewalk report for dataset '{dataset}'.\n"
        + (
            "SYNTHETIC DATA: these results come from bags generated by `sidewalk generate`, "
            "not from real robot recordings.\n"
            if synthetic
            else ""
        )
        + "cdf.png/svg: % of scenarios with Hausdorff <= threshold (paper Fig. 3).\n"
        "summary.csv/md: per planner and per SCAND tag / situation.\n"
        "scores.csv/parquet: one row per (scenario, planner config); tags and situations are "
        "';'-separated in the CSV.\n"
    )
    files = (cdf_png, cdf_svg, summary_csv, summary_md, scores_csv, scores_parquet, readme)
    return ReportFiles(out_dir, files, synthetic)
