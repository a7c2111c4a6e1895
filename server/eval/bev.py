"""Bird's-eye view of one scenario: costmap, LiDAR, people, demonstration (green), plans."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from server.data.scenarios import Scenario
from server.planners.base import PlanResult

PLAN_COLOURS = ("red", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:cyan")
REASON_CHARS = 60  # a failed plan's reason is cut to this in the legend


def plan_label(name: str, plan: PlanResult, score_m: float | None) -> str:
    """The legend entry of one plan: its name, status and Hausdorff distance."""
    label = name
    if plan.layers.hybrid is not None:
        label += f" [{plan.layers.hybrid.vote}]"
    if plan.status == "failed":
        reason = plan.reason
        if len(reason) > REASON_CHARS:
            reason = reason[: REASON_CHARS - 3] + "..."
        return f"{label}: no path ({reason})"
    parts = ["partial"] if plan.status == "partial" else []
    if score_m is not None and math.isfinite(score_m):
        parts.append(f"H={score_m:.2f} m")
    return f"{label} ({', '.join(parts)})" if parts else label


def render_bev(
    scenario: Scenario,
    plans: Mapping[str, PlanResult],
    out: Path,
    *,
    scores: Mapping[str, float] | None = None,
    title: str | None = None,
) -> Path:
    """Write a PNG (or SVG, by suffix) of the scenario in the robot frame at t.

    The first plan with a ``costmap`` layer provides the background and the first with a
    ``people`` layer the people (circles with velocity arrows). A plan is drawn solid when
    ``ok``, dashed with its end marked when ``partial``; a ``failed`` plan has no line, only a
    legend entry "no path" with its reason. ``scores`` are Hausdorff distances (m) by plan name.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(6.0, 6.0), dpi=110)
    costmap = next((p.layers.costmap for p in plans.values() if p.layers.costmap is not None), None)
    if costmap is not None:
        h, w = costmap.cost.shape
        x0, y0 = costmap.origin_xy_robot
        r = costmap.resolution_m
        shown = np.where(costmap.cost == 255, 40, costmap.cost).astype(float)
        ax.imshow(
            shown,
            origin="lower",
            cmap="Greys",
            vmin=0,
            vmax=254,
            extent=(x0, x0 + w * r, y0, y0 + h * r),
            interpolation="nearest",
            alpha=0.8,
        )
    if scenario.scans_robot:
        pts = scenario.scans_robot[-1]
        band = (pts[:, 2] > 0.05) & (pts[:, 2] < 2.0)
        ax.scatter(
            pts[band, 0], pts[band, 1], s=0.6, c="tab:blue", alpha=0.5, label="LiDAR (last scan)"
        )
    people = next((p.layers.people for p in plans.values() if p.layers.people is not None), ())
    for person in people:
        ax.add_patch(
            Circle(
                (person.x_m, person.y_m),
                max(person.radius_m, 0.2),
                fill=False,
                color="black",
                lw=1.0,
            )
        )
        ax.arrow(
            person.x_m,
            person.y_m,
            person.vx_mps,
            person.vy_mps,
            head_width=0.15,
            color="black",
            length_includes_head=True,
        )
    demo = scenario.demo_robot
    ax.plot(demo[:, 0], demo[:, 1], color="green", lw=2.2, label="demonstration")
    for (name, plan), colour in zip(plans.items(), PLAN_COLOURS * 4, strict=False):
        path = plan.path_robot
        label = plan_label(name, plan, None if scores is None else scores.get(name))
        if plan.status == "failed":
            ax.plot([], [], color=colour, ls="none", marker="x", ms=8, mew=2, label=label)
        elif plan.status == "partial":
            ax.plot(path[:, 0], path[:, 1], color=colour, lw=1.6, ls="--", label=label)
            ax.plot(path[-1:, 0], path[-1:, 1], color=colour, marker="o", ms=6, mfc="none")
        else:
            ax.plot(path[:, 0], path[:, 1], color=colour, lw=1.6, label=label)
    ax.plot([0], [0], marker="^", color="black", ms=8)
    ax.plot(
        [scenario.goal_robot[0]],
        [scenario.goal_robot[1]],
        marker="*",
        color="gold",
        mec="black",
        ms=14,
        label="goal",
    )
    lo = np.minimum(demo.min(axis=0), [0.0, 0.0]) - 3.0
    hi = np.maximum(demo.max(axis=0), [0.0, 0.0]) + 3.0
    span = float(max(hi - lo))
    mid = (hi + lo) / 2
    ax.set_xlim(mid[0] - span / 2, mid[0] + span / 2)
    ax.set_ylim(mid[1] - span / 2, mid[1] + span / 2)
    ax.set_aspect("equal")
    ax.set_xlabel("x forward [m] (robot frame at t)")
    ax.set_ylabel("y left [m]")
    syn = " — SYNTHETIC data" if scenario.synthetic else ""
    ax.set_title(title or f"scenario {scenario.id} t={scenario.t_s:.1f} s{syn}", fontsize=9)
    ax.legend(loc="upper left", fontsize=7)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out
