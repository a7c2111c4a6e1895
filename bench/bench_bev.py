"""Bird's-eye-view render time per scenario: the renderer alone and the whole
`GET /scenarios/{id}/bev.png` endpoint.

Data: one generated SYNTHETIC Jackal campus bag (made once in bench/out/bev/), ingested into a
throwaway SIDEWALK_HOME; N scenarios spread over the bag.

(a) OURS, renderer alone: `server.eval.bev.render_bev` (matplotlib object API, 6 x 6 in at
    110 dpi = 660 x 660 px, legend, title, axis labels, a fixed axes rectangle, figures reused
    between renders, RGB PNG at zlib level 1) over precomputed plans of the
    chosen planners, all layers (costmap, LiDAR, people), to a PNG file.
    Our renderer already is matplotlib, so there are two references, both drawing the same
    layers (costmap image, last LiDAR scan, people with velocity arrows, demonstration in
    green, planner paths, robot and goal) to a 660 x 660 PNG:
    - REFERENCE mpl-min: the same artists with matplotlib's object API (Figure +
      FigureCanvasAgg, no pyplot), without legend, title, labels or tight_layout: the
      matplotlib floor for these layers;
    - REFERENCE pil: what our renderer is not: numpy rasterisation + Pillow's ImageDraw
      (no anti-aliasing, no axes, no text).
(b) OURS, endpoint: `GET /scenarios/{id}/bev.png?planners=...&layers=costmap,people,lidar`
    through the FastAPI app in process (fastapi TestClient): loads the scenario with its scans,
    runs the planners now, renders. REFERENCE: the same work by direct calls
    (`load_scenario` + `plan` + `render_bev`), so the ratio is what the app adds.

Per scenario the median of --repeats renders is kept; the tables give the median and p90 of
those over the N scenarios, one process, one thread. In (a) the three renderers take turns on
every render, so a machine's changing load weighs on each alike.

    .venv/bin/python bench/bench_bev.py [--scenarios 30] [--repeats 3]
        [--planners move_base_social,straight_line]
"""

from __future__ import annotations

import argparse
import io
import os
import statistics
import tempfile
import time
import warnings
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out" / "bev"
DPI, INCHES = 110, 6.0
PX = int(DPI * INCHES)  # 660, our renderer's pixel size
COLOURS = ("red", "tab:orange", "tab:purple", "tab:brown", "tab:pink", "tab:cyan")
RGB = {
    "red": (255, 0, 0),
    "tab:orange": (255, 127, 14),
    "tab:purple": (148, 103, 189),
    "tab:brown": (140, 86, 75),
    "tab:pink": (227, 119, 194),
    "tab:cyan": (23, 190, 207),
}


def view(sc: Any) -> tuple[float, float, float]:
    """(x_min, y_min, span): the square our renderer shows (demonstration + 3 m)."""
    demo = sc.demo_robot
    lo = np.minimum(demo.min(axis=0), [0.0, 0.0]) - 3.0
    hi = np.maximum(demo.max(axis=0), [0.0, 0.0]) + 3.0
    span = float(max(hi - lo))
    mid = (hi + lo) / 2
    return float(mid[0] - span / 2), float(mid[1] - span / 2), span


def layers_of(plans: Mapping[str, Any]) -> tuple[Any, list[Any]]:
    costmap = next((p.layers.costmap for p in plans.values() if p.layers.costmap is not None), None)
    found = (p.layers.people for p in plans.values() if p.layers.people is not None)
    people = list(next(found, ()))
    return costmap, people


def lidar_band(sc: Any) -> np.ndarray:
    if not sc.scans_robot:
        return np.zeros((0, 2))
    pts = sc.scans_robot[-1]
    return pts[(pts[:, 2] > 0.05) & (pts[:, 2] < 2.0), :2]


# ------------------------------------------------------------------------------ references
def render_mpl_min(sc: Any, plans: Mapping[str, Any]) -> bytes:
    """The same layers with matplotlib's object API: no pyplot, no legend/title/labels."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    fig = Figure(figsize=(INCHES, INCHES), dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0, 0, 1, 1))
    costmap, people = layers_of(plans)
    if costmap is not None:
        h, w = costmap.cost.shape
        x0, y0 = costmap.origin_xy_robot
        r = costmap.resolution_m
        shown = np.where(costmap.cost == 255, 40, costmap.cost)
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
    pts = lidar_band(sc)
    ax.scatter(pts[:, 0], pts[:, 1], s=0.6, c="tab:blue", alpha=0.5)
    for p in people:
        ax.add_patch(Circle((p.x_m, p.y_m), max(p.radius_m, 0.2), fill=False, color="black"))
        ax.arrow(
            p.x_m,
            p.y_m,
            p.vx_mps,
            p.vy_mps,
            head_width=0.15,
            color="black",
            length_includes_head=True,
        )
    ax.plot(sc.demo_robot[:, 0], sc.demo_robot[:, 1], color="green", lw=2.2)
    for plan, colour in zip(plans.values(), COLOURS * 4, strict=False):
        if plan.path_robot.shape[0]:
            ax.plot(plan.path_robot[:, 0], plan.path_robot[:, 1], color=colour, lw=1.6)
    ax.plot([0], [0], marker="^", color="black", ms=8)
    ax.plot([sc.goal_robot[0]], [sc.goal_robot[1]], marker="*", color="gold", mec="black", ms=14)
    x_min, y_min, span = view(sc)
    ax.set_xlim(x_min, x_min + span)
    ax.set_ylim(y_min, y_min + span)
    ax.set_aspect("equal")
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    return buf.getvalue()


def render_pil(sc: Any, plans: Mapping[str, Any]) -> bytes:
    """The same layers rasterised with numpy and drawn with Pillow's ImageDraw."""
    from PIL import Image, ImageDraw

    x_min, y_min, span = view(sc)
    scale = PX / span
    centres = (np.arange(PX) + 0.5) / scale
    xs, ys = x_min + centres, y_min + span - centres  # image rows go down, y goes up
    img = np.full((PX, PX, 3), 255, dtype=np.uint8)
    costmap, people = layers_of(plans)
    if costmap is not None:
        h, w = costmap.cost.shape
        x0, y0 = costmap.origin_xy_robot
        r = costmap.resolution_m
        cols = np.floor((xs - x0) / r).astype(int)
        rows = np.floor((ys - y0) / r).astype(int)
        ok_c, ok_r = (cols >= 0) & (cols < w), (rows >= 0) & (rows < h)
        shown = np.where(costmap.cost == 255, 40, costmap.cost).astype(np.float32)
        grey = (255 - 0.8 * shown * (255 / 254)).astype(np.uint8)  # Greys at alpha 0.8 on white
        patch = grey[np.ix_(rows[ok_r], cols[ok_c])]
        img[np.ix_(np.flatnonzero(ok_r), np.flatnonzero(ok_c))] = patch[..., None]
    pts = lidar_band(sc)
    if len(pts):
        u = ((pts[:, 0] - x_min) * scale).astype(int)
        v = ((y_min + span - pts[:, 1]) * scale).astype(int)
        keep = (u >= 0) & (u < PX - 1) & (v >= 0) & (v < PX - 1)
        for du in (0, 1):  # 2 x 2 px dots, about matplotlib's s=0.6 marker
            for dv in (0, 1):
                img[v[keep] + dv, u[keep] + du] = (31, 119, 180)
    im = Image.fromarray(img)
    draw = ImageDraw.Draw(im)

    def px(xy: np.ndarray) -> list[tuple[float, float]]:
        xy = np.atleast_2d(xy)
        return list(
            zip(
                ((xy[:, 0] - x_min) * scale).tolist(),
                ((y_min + span - xy[:, 1]) * scale).tolist(),
                strict=True,
            )
        )

    for p in people:
        (cx, cy), rr = px(np.array([p.x_m, p.y_m]))[0], max(p.radius_m, 0.2) * scale
        draw.ellipse((cx - rr, cy - rr, cx + rr, cy + rr), outline=(0, 0, 0), width=1)
        draw.line(
            px(np.array([[p.x_m, p.y_m], [p.x_m + p.vx_mps, p.y_m + p.vy_mps]])),
            fill=(0, 0, 0),
            width=1,
        )
    draw.line(px(sc.demo_robot), fill=(0, 128, 0), width=3, joint="curve")
    for plan, colour in zip(plans.values(), COLOURS * 4, strict=False):
        if plan.path_robot.shape[0] > 1:
            draw.line(px(plan.path_robot), fill=RGB[colour], width=2)
    (rx, ry), (gx, gy) = px(np.zeros(2))[0], px(sc.goal_robot)[0]
    draw.polygon([(rx, ry - 6), (rx - 5, ry + 4), (rx + 5, ry + 4)], fill=(0, 0, 0))
    star = [
        (
            gx + (9 if k % 2 == 0 else 4) * np.sin(k * np.pi / 5),
            gy - (9 if k % 2 == 0 else 4) * np.cos(k * np.pi / 5),
        )
        for k in range(10)
    ]
    draw.polygon(star, fill=(255, 215, 0), outline=(0, 0, 0))
    buf = io.BytesIO()
    im.save(buf, format="PNG")
    return buf.getvalue()


# ------------------------------------------------------------------------------------ timing
def per_scenario(fn: Callable[[int], Any], n: int, repeats: int) -> list[float]:
    """Median over ``repeats`` of fn(i) for each scenario index i (seconds)."""
    fn(0)  # warm-up: imports, font cache, numba
    out = []
    for i in range(n):
        ts = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            fn(i)
            ts.append(time.perf_counter() - t0)
        out.append(statistics.median(ts))
    return out


def per_scenario_side_by_side(
    fns: list[Callable[[int], Any]], n: int, repeats: int
) -> list[list[float]]:
    """``per_scenario`` for several functions, taking turns on each render: a load that comes
    and goes on a shared machine then weighs on all of them alike, not on whichever ran then."""
    for fn in fns:
        fn(0)  # warm-up
    out: list[list[float]] = [[] for _ in fns]
    for i in range(n):
        ts: list[list[float]] = [[] for _ in fns]
        for _ in range(repeats):
            for k, fn in enumerate(fns):
                t0 = time.perf_counter()
                fn(i)
                ts[k].append(time.perf_counter() - t0)
        for k in range(len(fns)):
            out[k].append(statistics.median(ts[k]))
    return out


def stats_ms(ts: list[float]) -> tuple[float, float]:
    return statistics.median(ts) * 1e3, float(np.percentile(ts, 90)) * 1e3


def main() -> None:
    fmt = argparse.RawDescriptionHelpFormatter
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=fmt)
    ap.add_argument("--scenarios", type=int, default=30, help="scenarios timed")
    ap.add_argument("--repeats", type=int, default=3, help="renders per scenario (median kept)")
    ap.add_argument(
        "--planners",
        default="move_base_social,straight_line",
        help="plans drawn (the first with a costmap gives the background)",
    )
    ap.add_argument("--save", type=Path, default=None, help="write one PNG of each to DIR")
    args = ap.parse_args()
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    names = [p.strip() for p in args.planners.split(",") if p.strip()]

    bags = sorted((OUT / "bags").glob("*.bag"))
    if not bags:
        from server.sim.generate import generate

        generate(OUT / "bags", robot="jackal", bags=1, seconds=60, seed=41, camera=False)
        bags = sorted((OUT / "bags").glob("*.bag"))

    with tempfile.TemporaryDirectory() as tmp:
        home = Path(tmp)
        os.environ["SIDEWALK_HOME"] = str(home)
        os.environ.pop("SIDEWALK_DATABASE_URL", None)  # a throwaway SQLite, whatever is set
        from server.db.engine import get_engine
        from server.settings import get_settings

        get_settings.cache_clear()
        get_engine.cache_clear()
        warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
        from fastapi.testclient import TestClient
        from sqlmodel import Session, select

        from server.api.main import create_app
        from server.data.ingest import ingest_paths
        from server.data.queries import load_scenario
        from server.db import migrate
        from server.db.models import Scenario
        from server.eval.bev import render_bev
        from server.eval.evaluate import score_plan
        from server.planners.registry import make_planner

        migrate.upgrade()
        engine = get_engine()
        ingest_paths(bags, "bev", engine=engine, home=home)
        with Session(engine) as s:
            all_ids = list(s.exec(select(Scenario.id)).all())
        n = min(args.scenarios, len(all_ids))
        ids = [all_ids[i] for i in np.linspace(0, len(all_ids) - 1, n).astype(int)]
        planners = {name: make_planner(name) for name in names}
        scs = [load_scenario(engine, i, with_scans=True) for i in ids]
        plans = [{k: p.plan(sc) for k, p in planners.items()} for sc in scs]
        scores = [
            {k: float(score_plan(r, sc.demo_robot)["hausdorff"]) for k, r in pl.items()}
            for sc, pl in zip(scs, plans, strict=True)
        ]
        n_people = [len(layers_of(pl)[1]) for pl in plans]
        n_pts = [len(lidar_band(sc)) for sc in scs]
        print(
            f"SYNTHETIC data: {len(bags)} generated Jackal bag, {len(all_ids)} scenarios; {n} "
            f"timed, {args.repeats} renders each (median kept); planners {', '.join(names)}; "
            f"{statistics.median(n_pts):.0f} LiDAR points and {statistics.median(n_people):.0f} "
            f"people per view (median); {PX} x {PX} px; one process\n"
        )
        png = home / "bev.png"
        sizes: dict[str, list[int]] = {"ours": [], "mpl-min": [], "pil": []}

        def ours(i: int) -> None:
            render_bev(scs[i], plans[i], png, scores=scores[i])
            sizes["ours"].append(png.stat().st_size)

        def mpl_min(i: int) -> None:
            sizes["mpl-min"].append(len(render_mpl_min(scs[i], plans[i])))

        def pil(i: int) -> None:
            sizes["pil"].append(len(render_pil(scs[i], plans[i])))

        if args.save:
            args.save.mkdir(parents=True, exist_ok=True)
            render_bev(scs[0], plans[0], args.save / "ours.png", scores=scores[0])
            (args.save / "mpl-min.png").write_bytes(render_mpl_min(scs[0], plans[0]))
            (args.save / "pil.png").write_bytes(render_pil(scs[0], plans[0]))

        t_ours, t_mpl, t_pil = per_scenario_side_by_side([ours, mpl_min, pil], n, args.repeats)
        o50, o90 = stats_ms(t_ours)
        print("(a) renderer alone, precomputed plans, all layers")
        print("| renderer | median ms | p90 ms | median PNG KB | ours / this (median) |")
        print("|---|---:|---:|---:|---:|")
        for label, ts, key in (
            ("ours: `render_bev` (object API, legend, labels)", t_ours, "ours"),
            ("reference mpl-min: matplotlib object API, same artists, no text", t_mpl, "mpl-min"),
            ("reference pil: numpy + Pillow ImageDraw", t_pil, "pil"),
        ):
            m50, m90 = stats_ms(ts)
            kb = statistics.median(sizes[key]) / 1024
            print(f"| {label} | {m50:.1f} | {m90:.1f} | {kb:.0f} | {o50 / m50:.2f}x |")

        query = f"planners={','.join(names)}&layers=costmap,people,lidar"
        with TestClient(create_app()) as client:

            def endpoint(i: int) -> None:
                r = client.get(f"/api/v1/scenarios/{ids[i]}/bev.png?{query}")
                assert r.status_code == 200 and r.content[:4] == b"\x89PNG", r.text[:300]

            def direct(i: int) -> None:
                sc = load_scenario(engine, ids[i], with_scans=True)
                pl = {k: p.plan(sc) for k, p in planners.items()}
                sco = {k: float(score_plan(r, sc.demo_robot)["hausdorff"]) for k, r in pl.items()}
                render_bev(sc, pl, png, scores=sco)
                png.read_bytes()

            def load_only(i: int) -> None:
                load_scenario(engine, ids[i], with_scans=True)

            def plan_only(i: int) -> None:
                for p in planners.values():
                    p.plan(scs[i])

            t_end = per_scenario(endpoint, n, args.repeats)
            t_dir = per_scenario(direct, n, args.repeats)
            t_load = per_scenario(load_only, n, args.repeats)
            t_plan = per_scenario(plan_only, n, args.repeats)
        e50, e90 = stats_ms(t_end)
        d50, d90 = stats_ms(t_dir)
        print(f"\n(b) GET /scenarios/{{id}}/bev.png?{query} (TestClient, in process)")
        print("| | median ms | p90 ms |")
        print("|---|---:|---:|")
        print(f"| ours: the endpoint | {e50:.1f} | {e90:.1f} |")
        print(
            f"| reference: direct calls (load + plan + score + render_bev) | {d50:.1f} | "
            f"{d90:.1f} |"
        )
        print(f"| ratio endpoint / direct | {e50 / d50:.2f}x | {e90 / d90:.2f}x |")
        l50, _ = stats_ms(t_load)
        p50, _ = stats_ms(t_plan)
        print(
            f"\nbreakdown (medians): load_scenario with scans {l50:.1f} ms, planning "
            f"{p50:.1f} ms, render_bev {o50:.1f} ms; render is {o50 / e50:.0%} of the endpoint"
        )


if __name__ == "__main__":
    main()
