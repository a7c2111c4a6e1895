"""Bird's-eye view of one scenario: costmap, LiDAR, people, demonstration (green), plans.

Drawn with matplotlib's object API (a ``Figure`` on its own ``FigureCanvasAgg``, no pyplot):
no global figure state, so API threads render at once without a lock.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from functools import lru_cache
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from server.data.scenarios import Scenario
from server.planners.base import PlanResult

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

PLAN_COLOURS = ("red", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:cyan")
REASON_CHARS = 60  # a failed plan's reason is cut to this in the legend
FIG_INCHES = 6.0  # in, square
FIG_DPI = 110  # 660 x 660 px
# Where the (square) axes sit, as figure fractions (left, bottom, width, height): what
# tight_layout found for these fonts and tick labels, fixed, because tight_layout draws every
# text once more to measure it, the largest single cost of a render.
AXES_RECT = (0.117, 0.097, 0.848, 0.848)
# Blank figures kept for the next render: building a Figure, its Axes and their ticks is a
# fifth of a render. A figure is used by one render at a time (taken off the deque, which
# is thread-safe, and put back emptied), so renders on several threads need no lock.
KEEP_FIGURES = 4
_idle: deque[tuple[Figure, Axes]] = deque()


def _take_figure() -> tuple[Figure, Axes]:
    try:
        return _idle.pop()
    except IndexError:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        fig = Figure(figsize=(FIG_INCHES, FIG_INCHES), dpi=FIG_DPI)
        FigureCanvasAgg(fig)  # attaches itself; savefig picks another canvas for .svg
        ax = fig.add_axes(AXES_RECT)
        ax.set_aspect("equal")
        ax.set_xlabel("x forward [m] (robot frame at t)")
        ax.set_ylabel("y left [m]")
        return fig, ax


def _give_back(fig: Figure, ax: Axes) -> None:
    """Remove what a render drew (the axes, labels and ticks stay) and keep the figure."""
    for artist in (*ax.lines, *ax.patches, *ax.images, *ax.collections, *ax.texts, *ax.artists):
        artist.remove()
    legend = ax.get_legend()
    if legend is not None:
        legend.remove()
    if len(_idle) < KEEP_FIGURES:
        _idle.append((fig, ax))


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
    fig, ax = _take_figure()
    png = out.suffix.lower() == ".png"
    _draw(ax, scenario, plans, scores, title, raster=png)
    out.parent.mkdir(parents=True, exist_ok=True)
    # A render that fails leaves its figure to the garbage collector, never half-drawn in
    # the deque.
    if not png:
        fig.savefig(out)  # SVG, PDF...: by suffix
    else:
        from PIL import Image

        # The figure is opaque (white), so RGB, and zlib level 1: a third of the time of
        # savefig's RGBA at level 6 for about the same size (measured: bench/bench_bev.py).
        canvas = fig.canvas
        canvas.draw()
        rgba = canvas.buffer_rgba()  # type: ignore[attr-defined]
        image = Image.frombuffer("RGBA", canvas.get_width_height(), rgba, "raw", "RGBA", 0, 1)
        image.convert("RGB").save(out, format="png", compress_level=1)
    _give_back(fig, ax)
    return out


@lru_cache(maxsize=1)
def _greys_lut() -> np.ndarray:
    """(256, 4) uint8: cost 0..254 through the Greys colormap at 80 % opacity; unknown (255)
    drawn as cost 40."""
    from matplotlib import colormaps

    lut = colormaps["Greys"](np.clip(np.arange(256) / 254.0, 0.0, 1.0), alpha=0.8, bytes=True)
    lut[255] = lut[40]
    lut.setflags(write=False)
    return lut


def _costmap_rgba(cost: np.ndarray) -> np.ndarray:
    """The costmap as an RGBA image: one table lookup, instead of matplotlib normalising and
    colour-mapping the array on every draw."""
    return np.ascontiguousarray(_greys_lut()[cost.astype(np.uint8, copy=False)])


@lru_cache(maxsize=1)
def _costmap_layer() -> type:
    """The costmap layer of a PNG, a matplotlib ``Artist`` (made on first use, so importing
    this module does not import matplotlib)."""
    from matplotlib.artist import Artist

    class _CostmapLayer(Artist):
        """The costmap drawn as imshow(interpolation="nearest") draws it, by sampling each
        canvas pixel's centre in numpy and handing the pixels to the renderer: imshow's
        general resampling pipeline (float conversions of the whole output, alpha passes)
        costs several times that for the same picture."""

        zorder = 0  # under everything, as an image

        def __init__(self, rgba: np.ndarray, origin_xy: tuple[float, float], cell_m: float):
            super().__init__()
            self.rgba, self.origin_xy, self.cell_m = rgba, origin_xy, cell_m

        def draw(self, renderer: Any) -> None:
            ax = self.axes
            if ax is None or not self.get_visible():
                return
            box = ax.bbox  # canvas pixels
            x0, y0 = math.floor(box.x0), math.floor(box.y0)
            w, h = math.ceil(box.x1) - x0, math.ceil(box.y1) - y0
            to_data = ax.transData.inverted()
            xs = to_data.transform(np.column_stack([x0 + np.arange(w) + 0.5, np.full(w, y0)]))
            ys = to_data.transform(np.column_stack([np.full(h, x0), y0 + np.arange(h) + 0.5]))
            cols = np.floor((xs[:, 0] - self.origin_xy[0]) / self.cell_m).astype(np.int64)
            rows = np.floor((ys[:, 1] - self.origin_xy[1]) / self.cell_m).astype(np.int64)
            n_rows, n_cols = self.rgba.shape[:2]
            # Cells are monotonic in pixels, so the covered pixels are one block: only it is
            # sampled and blended, one 32-bit RGBA word per pixel.
            in_c = np.flatnonzero((cols >= 0) & (cols < n_cols))
            in_r = np.flatnonzero((rows >= 0) & (rows < n_rows))
            if in_c.size and in_r.size:
                words = self.rgba.view(np.uint32)[..., 0]
                block = words.take(rows[in_r], axis=0).take(cols[in_c], axis=1)
                img = np.ascontiguousarray(block).view(np.uint8).reshape(*block.shape, 4)
                gc = renderer.new_gc()
                gc.set_clip_rectangle(box)
                # row 0 at the bottom, as y0 is
                renderer.draw_image(gc, x0 + int(in_c[0]), y0 + int(in_r[0]), img)
                gc.restore()
            self.stale = False

    return _CostmapLayer


def _draw(
    ax: Axes,
    scenario: Scenario,
    plans: Mapping[str, PlanResult],
    scores: Mapping[str, float] | None,
    title: str | None,
    *,
    raster: bool,
) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Circle, FancyArrow

    # Lines and patches go in with add_artist, not plot/add_patch: the view is set below, so
    # the data limits those keep up to date (Bézier extrema of every circle) are wasted work.
    def line(x: ArrayLike, y: ArrayLike, **style: Any) -> None:
        ax.add_artist(Line2D(x, y, **style))

    costmap = next((p.layers.costmap for p in plans.values() if p.layers.costmap is not None), None)
    if costmap is not None:
        h, w = costmap.cost.shape
        x0, y0 = costmap.origin_xy_robot
        r = costmap.resolution_m
        if raster:  # a PNG: the costmap sampled straight onto the canvas's pixels
            ax.add_artist(_costmap_layer()(_costmap_rgba(costmap.cost), (x0, y0), r))
        else:  # vector output keeps the costmap's own cells
            ax.imshow(
                _costmap_rgba(costmap.cost),
                origin="lower",
                extent=(x0, x0 + w * r, y0, y0 + h * r),
                interpolation="nearest",
            )
    if scenario.scans_robot:
        pts = scenario.scans_robot[-1]
        band = (pts[:, 2] > 0.05) & (pts[:, 2] < 2.0)
        # One marker stamped per point (Agg's draw_markers), not a collection of paths as
        # scatter draws: dots that look like scatter(s=0.6), far cheaper to draw.
        line(
            pts[band, 0],
            pts[band, 1],
            ls="none",
            marker="o",
            ms=math.sqrt(0.6),
            mew=1.0,
            color="tab:blue",
            alpha=0.5,
            label="LiDAR (last scan)",
        )
    people = next((p.layers.people for p in plans.values() if p.layers.people is not None), ())
    for person in people:
        ax.add_artist(
            Circle(
                (person.x_m, person.y_m),
                max(person.radius_m, 0.2),
                fill=False,
                color="black",
                lw=1.0,
            )
        )
        ax.add_artist(
            FancyArrow(
                person.x_m,
                person.y_m,
                person.vx_mps,
                person.vy_mps,
                head_width=0.15,
                color="black",
                length_includes_head=True,
            )
        )
    demo = scenario.demo_robot
    line(demo[:, 0], demo[:, 1], color="green", lw=2.2, label="demonstration")
    for (name, plan), colour in zip(plans.items(), PLAN_COLOURS * 4, strict=False):
        path = plan.path_robot
        label = plan_label(name, plan, None if scores is None else scores.get(name))
        if plan.status == "failed":
            line([], [], color=colour, ls="none", marker="x", ms=8, mew=2, label=label)
        elif plan.status == "partial":
            line(path[:, 0], path[:, 1], color=colour, lw=1.6, ls="--", label=label)
            line(path[-1:, 0], path[-1:, 1], color=colour, marker="o", ms=6, mfc="none")
        else:
            line(path[:, 0], path[:, 1], color=colour, lw=1.6, label=label)
    line([0], [0], marker="^", color="black", ms=8)
    line(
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
    syn = " — SYNTHETIC data" if scenario.synthetic else ""
    # y given: where matplotlib would put it (nothing sits above the axes), without measuring
    # the tick labels on every draw to find that out.
    ax.set_title(title or f"scenario {scenario.id} t={scenario.t_s:.1f} s{syn}", fontsize=9, y=1.0)
    ax.legend(loc="upper left", fontsize=7)
