"""Bird's-eye view of one scenario: costmap, LiDAR, people, demonstration (green), plans."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from server.data.scenarios import Scenario
from server.planners.base import PlanResult

PLAN_COLOURS = ("red", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:cyan")


def render_bev(
    scenario: Scenario,
    plans: Mapping[str, PlanResult],
    out: Path,
    *,
    scores: Mapping[str, float] | None = None,
    title: str | None = None,
) -> Path:
    """Write a PNG (or SVG, by suffix) of the scenario in the robot frame at t.

    The first plan that carries a ``costmap`` layer provides the background; ``people`` layers
    (lists of objects with ``x_m``, ``y_m``, ``vx_mps``, ``vy_mps``, ``radius_m``) are drawn
    as circles with velocity arrows.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6.0, 6.0), dpi=110)
    costmap = next((p.layers["costmap"] for p in plans.values() if "costmap" in p.layers), None)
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
    people: list[Any] = next(
        (list(p.layers["people"]) for p in plans.values() if "people" in p.layers), []
    )
    for person in people:
        ax.add_patch(
            plt.Circle(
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
        label = name if scores is None or name not in scores else f"{name} (H={scores[name]:.2f} m)"
        if path.shape[0]:
            ax.plot(path[:, 0], path[:, 1], color=colour, lw=1.6, label=label)
        else:
            ax.plot([], [], color=colour, label=f"{label}: no plan")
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
