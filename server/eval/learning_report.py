"""The paper's second figure: CDFs of move_base, BC and the hybrid on the in-distribution test
split and on an out-of-distribution dataset, side by side, with % <= eps and % > deviation."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from sqlalchemy.engine import Engine
from sqlmodel import Session, select

from server.data.queries import dataset_id
from server.db.models import LearningSplit
from server.eval.compliance import (
    DEFAULT_DEVIATION_M,
    DEFAULT_EPS_M,
    cdf,
    default_thresholds,
    summarise,
)
from server.eval.results import ScoreRow, load_scores

LEARNING_PLANNERS = ("move_base", "bc", "hybrid")


@dataclass(frozen=True)
class LearningReport:
    """What ``write_learning_report`` wrote and the numbers in its table."""

    files: tuple[Path, ...]
    table: dict[str, dict[str, tuple[int, float, float]]]  # split -> planner -> (n, %<=, %>)
    synthetic: bool


def _latest_config_rows(rows: Sequence[ScoreRow], planner: str) -> list[ScoreRow]:
    """Scores of the newest config of ``planner`` (the last one evaluated)."""
    ids = [r.planner_config_id for r in rows if r.planner == planner]
    if not ids:
        return []
    newest = max(ids)
    return [r for r in rows if r.planner_config_id == newest]


def write_learning_report(
    engine: Engine,
    dataset: str,
    ood_dataset: str | None,
    out_dir: Path,
    *,
    split: str = "default",
    planners: Sequence[str] = LEARNING_PLANNERS,
    eps: float = DEFAULT_EPS_M,
    deviation: float = DEFAULT_DEVIATION_M,
) -> LearningReport:
    """Write ``learning_cdf.png/svg`` and ``learning_summary.md/csv`` into ``out_dir``."""
    with Session(engine) as session:
        try:
            ds_id = dataset_id(session, dataset)
        except LookupError as exc:
            raise ValueError(str(exc)) from exc
        sp = session.exec(
            select(LearningSplit).where(
                LearningSplit.dataset_id == ds_id, LearningSplit.name == split
            )
        ).first()
    if sp is None:
        msg = (
            f"dataset '{dataset}' has no learning split '{split}': "
            f"train a model first (`sidewalk train bc --dataset {dataset}`)"
        )
        raise ValueError(msg)
    test_bags = set(sp.bags.get("test", []))
    panels: dict[str, list[ScoreRow]] = {
        f"in-distribution test ({dataset})": [
            r for r in load_scores(engine, dataset) if r.bag_id in test_bags
        ],
    }
    if ood_dataset:
        panels[f"out-of-distribution ({ood_dataset})"] = load_scores(engine, ood_dataset)
    missing = [
        (name, p)
        for name, rows in panels.items()
        for p in planners
        if not _latest_config_rows(rows, p)
    ]
    if missing:
        what = "; ".join(f"{p} on {name}" for name, p in missing)
        msg = f"no scores for {what}: run `sidewalk evaluate` with those planners first"
        raise ValueError(msg)
    synthetic = any(r.synthetic for rows in panels.values() for r in rows)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    thresholds = default_thresholds(10.0, 0.05)
    fig, axes = plt.subplots(
        1, len(panels), figsize=(5.2 * len(panels), 4.2), dpi=120, sharey=True, squeeze=False
    )
    table: dict[str, dict[str, tuple[int, float, float]]] = {}
    for ax, (name, rows) in zip(axes[0], panels.items(), strict=True):
        table[name] = {}
        for p in planners:
            d = [r.hausdorff for r in _latest_config_rows(rows, p)]
            s = summarise(d, eps=eps, deviation=deviation)
            table[name][p] = (s.n, s.pct_compliant, s.pct_deviation)
            ax.plot(thresholds, cdf(d, thresholds), label=f"{p} (n={s.n})")
        ax.axvline(eps, color="0.5", ls="--", lw=0.8)
        ax.axvline(deviation, color="0.5", ls=":", lw=0.8)
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("Hausdorff distance threshold [m]")
        ax.set_xlim(0, 10)
        ax.set_ylim(0, 100)
        ax.grid(alpha=0.3)
        ax.legend(loc="lower right", fontsize=8)
    axes[0][0].set_ylabel("% of scenarios")
    syn = " — SYNTHETIC data" if synthetic else ""
    fig.suptitle(f"Geometric, learned and hybrid planners{syn}", fontsize=10)
    fig.tight_layout()
    out_dir.mkdir(parents=True, exist_ok=True)
    png, svg = out_dir / "learning_cdf.png", out_dir / "learning_cdf.svg"
    for path in (png, svg):
        fig.savefig(path)
    plt.close(fig)
    md = out_dir / "learning_summary.md"
    csv_path = out_dir / "learning_summary.csv"
    lines = [
        f"# Learned vs geometric planners{syn}",
        "",
        f"| split | planner | scenarios | % ≤ {eps:g} m | % > {deviation:g} m |",
        "|---|---|---:|---:|---:|",
    ]
    csv_lines = [f"split,planner,scenarios,pct_le_{eps:g}m,pct_gt_{deviation:g}m,synthetic"]
    for name, per in table.items():
        for p, (n, c, dv) in per.items():
            lines.append(f"| {name} | {p} | {n} | {c:.1f} | {dv:.1f} |")
            csv_lines.append(f'"{name}",{p},{n},{c:.2f},{dv:.2f},{str(synthetic).lower()}')
    md.write_text("\n".join(lines) + "\n")
    csv_path.write_text("\n".join(csv_lines) + "\n")
    return LearningReport((png, svg, md, csv_path), table, synthetic)
