"""The ``sidewalk`` command: a stable machine interface (``--json``) and a teaching ``--help``."""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import typer
from rich.console import Console
from rich.markup import escape
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
from rich.table import Table

app = typer.Typer(
    name="sidewalk",
    help=(
        "Sidewalk: does a planner drive like a human? Ingest SCAND-style ROS1 bags, extract the "
        "paper's scenarios (2 s of sensing, a goal 10 m ahead on the human's path), run planners "
        "and score them by the Hausdorff distance to the human demonstration.\n\n"
        "Typical session:  sidewalk generate DIR  →  sidewalk ingest DIR --dataset NAME  →  "
        "sidewalk evaluate --dataset NAME --planners straight_line.  `sidewalk demo` does all "
        "of it on the synthetic campus. Data lives in $SIDEWALK_HOME (default ./.sidewalk)."
    ),
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)
db_app = typer.Typer(
    help="Database schema (Alembic migrations; the only way the schema changes).",
    no_args_is_help=True,
)
app.add_typer(db_app, name="db")

# Piped output (CI logs, files) gets wide tables instead of rich's 80-column default.
out = Console(width=None if sys.stdout.isatty() else 160)  # stdout: tables and JSON
err = Console(stderr=True, width=None if sys.stderr.isatty() else 160)  # progress, warnings


def _fail(message: str, code: int = 2) -> typer.Exit:
    err.print("[bold red]error:[/] ", end="")
    err.print(message, markup=False, highlight=False, soft_wrap=True)
    return typer.Exit(code)


def _progress() -> Progress:
    return Progress(
        TextColumn("[progress.description]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
        console=err,
        transient=False,
    )


def _db() -> Any:
    """Migrate (idempotent) and return the engine."""
    from server.db import migrate
    from server.db.engine import get_engine

    migrate.upgrade()
    return get_engine()


def _print_json(data: Any) -> None:
    sys.stdout.write(json.dumps(data, indent=None, separators=(",", ":")) + "\n")


# ----------------------------------------------------------------------------------- generate
@app.command()
def generate(
    outdir: Annotated[
        Path, typer.Argument(help="Folder for the bags and sidecar CSVs (created if needed).")
    ],
    family: Annotated[
        str,
        typer.Option(
            help="Scene family: 'campus' (in-distribution) or 'lab' (indoor, out-of-distribution)."
        ),
    ] = "campus",
    robot: Annotated[
        str,
        typer.Option(help="'jackal' or 'spot': SCAND topic names and message types of that robot."),
    ] = "jackal",
    bags: Annotated[int, typer.Option(min=1, help="Number of bags (each a different route).")] = 1,
    seconds: Annotated[
        float, typer.Option(min=5.0, help="Duration of each bag in seconds.")
    ] = 120.0,
    seed: Annotated[
        int, typer.Option(help="Random seed: the same arguments give byte-identical bags.")
    ] = 0,
    lidar_res_deg: Annotated[
        float,
        typer.Option(
            min=0.1,
            max=10.0,
            help="VLP-16 horizontal resolution in degrees (0.2 is the real sensor at 600 rpm; 2.0 keeps bags small).",
        ),
    ] = 2.0,
    camera: Annotated[bool, typer.Option(help="Write small compressed camera frames.")] = True,
    first_id: Annotated[
        int,
        typer.Option(
            min=1, help="Bag id of the first bag (the trailing number of SCAND file names)."
        ),
    ] = 1,
) -> None:
    """Write SYNTHETIC SCAND-format ROS1 bags of a simulated campus or lab.

    Real ROS1 bags (genuine md5sums) with SCAND's topics: odometry, /velodyne_points from a
    simulated VLP-16, /tf and /tf_static, joystick, compressed camera frames, plus the
    synthetic-only /sidewalk/people_gt ground truth. Sidecars: tags.csv (SCAND-style tags per
    bag) and situations.csv (labelled time ranges). Example:

        sidewalk generate data/campus --robot spot --bags 3 --seconds 180 --seed 7
    """
    from server.sim.generate import generate as run_generate

    if family not in ("campus", "lab"):
        raise _fail(f"--family must be 'campus' or 'lab' (got '{family}')")
    if robot not in ("jackal", "spot"):
        raise _fail(f"--robot must be 'jackal' or 'spot' (got '{robot}')")
    with _progress() as prog:
        task = prog.add_task(f"generate {family}/{robot} (synthetic)", total=1000)
        try:
            paths = run_generate(
                outdir,
                family=family,
                robot=robot,
                bags=bags,
                seconds=seconds,  # type: ignore[arg-type]
                seed=seed,
                lidar_h_res_deg=lidar_res_deg,
                camera=camera,
                first_id=first_id,
                progress=lambda f: prog.update(task, completed=int(f * 1000)),
            )
        except (ValueError, OSError) as exc:
            raise _fail(str(exc)) from exc
    for p in paths:
        out.print(str(p), highlight=False)


# ------------------------------------------------------------------------------------- ingest
def _parse_extrinsics(text: str | None) -> Any:
    from server.data.topic_map import Extrinsics

    if text is None:
        return None
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) != 6:
        raise _fail(
            f"--lidar-extrinsics expects 'x,y,z,roll,pitch,yaw' (m and degrees), got {text!r}"
        )
    return Extrinsics(tuple(vals[:3]), tuple(vals[3:]))  # type: ignore[arg-type]


@app.command()
def ingest(
    paths: Annotated[
        list[Path],
        typer.Argument(help="Bag files and/or folders (searched recursively for *.bag)."),
    ],
    dataset: Annotated[str, typer.Option(help="Dataset to add the bags to (created if new).")],
    robot: Annotated[
        str | None,
        typer.Option(
            help="Force the robot ('jackal' or 'spot') instead of recognising it from topics / file name."
        ),
    ] = None,
    topic_map: Annotated[
        Path | None,
        typer.Option(help="YAML topic map replacing the shipped server/data/robots.yaml."),
    ] = None,
    lidar_extrinsics: Annotated[
        str | None,
        typer.Option(
            help="base_link <- LiDAR as 'x,y,z,roll,pitch,yaw' (m, deg); used when the bag has no TF for the cloud frame."
        ),
    ] = None,
    history_s: Annotated[
        float, typer.Option(help="Seconds of observations in each scenario.")
    ] = 2.0,
    goal_m: Annotated[
        float, typer.Option(help="Goal distance: first recorded pose at least this far (m).")
    ] = 10.0,
    stride_s: Annotated[float, typer.Option(help="Seconds between scenario times.")] = 0.5,
    tags: Annotated[
        Path | None,
        typer.Option(help="SCAND-style tags CSV (bag,tags); default: tags.csv beside each bag."),
    ] = None,
    situations: Annotated[
        Path | None,
        typer.Option(
            help="Situations CSV (bag,situation,t_start_s,t_end_s); default: situations.csv beside each bag."
        ),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print one JSON object per bag instead of a table.")
    ] = False,
) -> None:
    """Ingest ROS1 bags: trajectory, LiDAR in base_link, joystick, camera index, scenarios.

    Each bag is streamed once (memory stays bounded); an unchanged bag (same SHA-256 and
    parameters) is skipped. A bad bag is reported with the reason and never stops the others;
    the exit code is 1 if any bag failed. Example:

        sidewalk ingest ~/scand/A_Spot_*.bag --dataset scand-spot
    """
    from server.data.ingest import IngestOptions, find_bags, ingest_bag
    from server.data.scenarios import ScenarioParams
    from server.data.topic_map import TopicMapError, load_topic_map
    from server.settings import get_settings

    try:
        sp = ScenarioParams(history_s=history_s, goal_distance_m=goal_m, stride_s=stride_s)
        opts = IngestOptions(
            robot=robot,
            topic_map_path=topic_map,
            lidar_extrinsics=_parse_extrinsics(lidar_extrinsics),
            scenario=sp,
            tags_csv=tags,
            situations_csv=situations,
        )
        tmap = load_topic_map(topic_map)
    except (ValueError, TopicMapError) as exc:
        raise _fail(str(exc)) from exc
    if robot is not None and robot not in tmap.robots:
        raise _fail(f"--robot must be one of {', '.join(tmap.robots)} (got '{robot}')")
    for p in paths:
        if not p.exists():
            err.print(
                f"[red]failed[/] {escape(str(p))}: no such file or folder",
                highlight=False,
                soft_wrap=True,
            )
    bag_files = find_bags([p for p in paths if p.exists()])
    missing = [p for p in paths if not p.exists()]
    if not bag_files and not missing:
        raise _fail(f"no *.bag files found in {', '.join(map(str, paths))}")
    engine = _db()
    home = get_settings().home
    outcomes = []
    with _progress() as prog:
        for bag in bag_files:
            task = prog.add_task(f"ingest {bag.name}", total=1000)
            o = ingest_bag(
                bag,
                dataset,
                engine=engine,
                arrays_root=home / "arrays",
                home=home,
                opts=opts,
                topic_map=tmap,
                progress=lambda _n, f, task=task: prog.update(task, completed=int(f * 1000)),
            )
            prog.update(task, completed=1000)
            outcomes.append(o)
            if o.status == "failed":
                err.print(f"[red]failed[/] {escape(o.message)}", highlight=False, soft_wrap=True)
            for w in o.warnings:
                err.print(
                    f"[yellow]warning[/] {escape(f'{bag}: {w}')}", highlight=False, soft_wrap=True
                )
    if as_json:
        for o in outcomes:
            _print_json(
                {
                    "path": str(o.path),
                    "status": o.status,
                    "message": o.message,
                    "bag_id": o.bag_id,
                    "robot": o.robot,
                    "scenarios": o.n_scenarios,
                    "warnings": o.warnings,
                }
            )
        for p in missing:
            _print_json(
                {"path": str(p), "status": "failed", "message": f"{p}: no such file or folder"}
            )
    else:
        table = Table(title=f"ingest → dataset '{dataset}'")
        for c in ("bag", "status", "robot", "scenarios", "note"):
            table.add_column(c, overflow="fold")
        for o in outcomes:
            table.add_row(
                o.path.name,
                o.status,
                o.robot or "",
                str(o.n_scenarios),
                o.message or "; ".join(o.warnings),
            )
        out.print(table)
    if missing or any(o.status == "failed" for o in outcomes):
        raise typer.Exit(1)


# ---------------------------------------------------------------------------------- scenarios
@app.command()
def scenarios(
    dataset: Annotated[str, typer.Option(help="Dataset name.")],
    bag: Annotated[str | None, typer.Option(help="Only scenarios of this bag (file name).")] = None,
    label: Annotated[
        str | None, typer.Option(help="Only scenarios carrying this tag or situation label.")
    ] = None,
    limit: Annotated[int | None, typer.Option(min=1, help="At most this many scenarios.")] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print a JSON array (the stable machine interface).")
    ] = False,
) -> None:
    """List a dataset's scenarios.

    With --json: an array of objects with id, bag, t (s since the bag's first odometry stamp),
    pose_odom [x, y, yaw], goal_odom [x, y], goal_robot [x, y], demo_robot [[x, y], ...]
    (robot frame at t: x forward, y left), has_lidar, robot, labels, synthetic.
    """
    from server.data.queries import list_scenarios

    engine = _db()
    try:
        items = list_scenarios(engine, dataset, bag=bag, label=label, limit=limit)
    except LookupError as exc:
        raise _fail(str(exc)) from exc
    if as_json:
        _print_json(items)
        return
    table = Table(
        title=f"scenarios of '{dataset}'"
        + (" (SYNTHETIC)" if any(i["synthetic"] for i in items) else "")
    )
    for c in ("id", "bag", "t [s]", "goal_robot [m]", "demo pts", "labels"):
        table.add_column(c)
    for i in items:
        table.add_row(
            str(i["id"]),
            i["bag"],
            f"{i['t']:.2f}",
            f"({i['goal_robot'][0]:.2f}, {i['goal_robot'][1]:.2f})",
            str(len(i["demo_robot"])),
            ", ".join(i["labels"]),
        )
    out.print(table)


# -------------------------------------------------------------------------------------- score
@app.command()
def score(
    scenario: Annotated[int, typer.Option(help="Scenario id (see `sidewalk scenarios`).")],
    path: Annotated[
        Path, typer.Option(help="JSON file holding [[x, y], ...] in the robot frame at t (m).")
    ],
    eps: Annotated[float, typer.Option(help="Compliance threshold (m).")] = 1.0,
) -> None:
    """Score a path you planned elsewhere against a scenario's demonstration; prints JSON.

    Output: {"scenario": id, "hausdorff": m, "compliant": bool, "frechet": m, "ade": m,
    "fde": m}. Only "hausdorff" is the paper's metric; the others are secondary.
    """
    from server.data.queries import load_scenario
    from server.eval.evaluate import score_path

    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise _fail(f"{path}: cannot read JSON ({exc})") from exc

    try:
        xy = np.asarray(data, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise _fail(f"{path}: expected [[x, y], ...] numbers ({exc})") from exc
    if xy.ndim != 2 or xy.shape[1] != 2 or xy.shape[0] == 0:
        raise _fail(f"{path}: expected a non-empty [[x, y], ...] array, got shape {list(xy.shape)}")
    if not np.isfinite(xy).all():
        raise _fail(f"{path}: path contains NaN or infinite values")
    engine = _db()
    try:
        sc = load_scenario(engine, scenario, with_scans=False)
    except LookupError as exc:
        raise _fail(str(exc)) from exc
    s = score_path(xy, sc.demo_robot)
    _print_json({"scenario": scenario, **s, "compliant": s["hausdorff"] <= eps, "eps": eps})


# ----------------------------------------------------------------------------------- evaluate
def _summary_json(tables: list[Any]) -> list[dict[str, Any]]:
    from dataclasses import asdict

    def clean(d: dict[str, Any]) -> dict[str, Any]:
        return {k: (None if isinstance(v, float) and v != v else v) for k, v in d.items()}

    return [
        {
            "planner": t.planner,
            "planner_config_id": t.planner_config_id,
            "synthetic": t.synthetic,
            "total": clean(asdict(t.total)),
            "per_bag": {b: clean(asdict(s)) for b, s in t.per_bag.items()},
            "per_tag": {k: clean(asdict(s)) for k, s in t.per_tag.items()},
            "per_situation": {k: clean(asdict(s)) for k, s in t.per_situation.items()},
        }
        for t in tables
    ]


def print_summary(tables: list[Any], dataset: str, *, labels: bool = True) -> None:
    """Scenarios per bag, % with Hausdorff <= 1 m and > 3 m, per planner; then per label
    (unless ``labels`` is False); then, for several planners, one comparison table."""

    def pct(v: float) -> str:
        return "–" if v != v else f"{v:.1f}"

    for t in tables:
        syn = " — SYNTHETIC data" if t.synthetic else ""
        table = Table(title=f"{t.planner} on '{dataset}'{syn}")
        for c in ("bag", "scenarios", "% ≤ 1 m", "% > 3 m", "median [m]"):
            table.add_column(c, justify="right" if c != "bag" else "left", overflow="fold")
        for b, s in t.per_bag.items():
            table.add_row(b, str(s.n), pct(s.pct_compliant), pct(s.pct_deviation), pct(s.median))
        s = t.total
        table.add_row(
            "[bold]all[/]",
            f"[bold]{s.n}[/]",
            f"[bold]{pct(s.pct_compliant)}[/]",
            f"[bold]{pct(s.pct_deviation)}[/]",
            f"[bold]{pct(s.median)}[/]",
        )
        out.print(table)
        if not labels:
            continue
        for what, groups in (
            ("SCAND tag (per bag)", t.per_tag),
            ("situation (time range)", t.per_situation),
        ):
            if not groups:
                continue
            lt = Table(title=f"{t.planner} per {what}{syn}")
            for c in (what.split(" (")[0], "scenarios", "% ≤ 1 m", "% > 3 m", "median [m]"):
                lt.add_column(
                    c, justify="left" if c == what.split(" (")[0] else "right", overflow="fold"
                )
            for lab, s in groups.items():
                lt.add_row(lab, str(s.n), pct(s.pct_compliant), pct(s.pct_deviation), pct(s.median))
            out.print(lt)


def print_comparison(tables: list[Any], dataset: str) -> None:
    """One row per planner: the paper's numbers side by side."""
    syn = " — SYNTHETIC data" if any(t.synthetic for t in tables) else ""
    table = Table(title=f"planners on '{dataset}'{syn}")
    for c in ("planner", "scenarios", "% ≤ 1 m", "% > 3 m", "median [m]", "p90 [m]"):
        table.add_column(c, justify="left" if c == "planner" else "right")
    for t in tables:
        s = t.total
        cells = [f"{v:.1f}" if v == v else "–" for v in (s.pct_compliant, s.pct_deviation)]
        cells += [f"{v:.2f}" if v == v else "–" for v in (s.median, s.p90)]
        table.add_row(t.planner, str(s.n), *cells)
    out.print(table)


def evaluate_with_progress(
    dataset: str,
    specs: list[Any],
    *,
    engine: Any,
    home: Path,
    jobs: int,
    scheduler: str | None = None,
) -> list[Any]:
    """``server.eval.evaluate.evaluate`` with one progress bar per planner."""
    from server.eval.evaluate import evaluate
    from server.eval.executors import make_executor

    executor = make_executor(workers=jobs, scheduler=scheduler)

    with _progress() as prog:
        tasks: dict[str, Any] = {}

        def on_progress(name: str, done: int, total: int) -> None:
            if name not in tasks:
                tasks[name] = prog.add_task(f"evaluate {name} on {dataset}", total=max(total, 1))
            prog.update(tasks[name], completed=done if total else 1)

        try:
            return evaluate(
                dataset, specs, engine=engine, home=home, executor=executor, progress=on_progress
            )
        finally:
            executor.close()


def _planner_specs(planners: str, set_: list[str], config: Path | None) -> list[Any]:
    """PlannerSpecs from `--planners a,b`, `--set [planner.]key=value` and `--config FILE`.

    An unprefixed key goes to every listed planner that has such a parameter.
    """
    from server.eval.evaluate import PlannerSpec
    from server.planners.registry import (
        PlannerError,
        available_planners,
        parameter_names,
        parse_set,
    )

    names = [p.strip() for p in planners.split(",") if p.strip()]
    if not names:
        raise PlannerError("--planners is empty")
    found = available_planners()
    unknown = [n for n in names if n not in found]
    if unknown:
        raise PlannerError(
            f"unknown planner(s) {', '.join(unknown)} (available: {', '.join(found)})"
        )
    pairs = parse_set(set_)
    params = {n: parameter_names(found[n]) for n in names}
    per_planner: dict[str, dict[str, str]] = {n: {} for n in names}
    for key, value in pairs.items():
        head, _, rest = key.partition(".")
        if head in names and rest:  # planner.key=value
            per_planner[head][rest] = value
            continue
        takers = [n for n in names if key in params[n]]
        if not takers:
            raise PlannerError(
                f"--set {key}: none of {', '.join(names)} has a parameter '{key}' "
                "(`sidewalk planners` lists them)"
            )
        for n in takers:
            per_planner[n][key] = value
    specs = [PlannerSpec(n, tuple(sorted(per_planner[n].items())), config) for n in names]
    return specs


@app.command()
def evaluate(
    dataset: Annotated[str, typer.Option(help="Dataset name.")],
    planners: Annotated[
        str, typer.Option(help="Comma-separated planner names (see `sidewalk planners`).")
    ] = "straight_line",
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set", help="Planner parameter override key=value (or planner.key=value); repeatable."
        ),
    ] = None,
    config: Annotated[
        Path | None,
        typer.Option(help="YAML/JSON planner parameters (`key: value`, or a section per planner)."),
    ] = None,
    jobs: Annotated[int, typer.Option(min=1, help="Worker processes.")] = 1,
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="Run on a Dask cluster instead of local processes: its scheduler, e.g. tcp://head-node:8786 (workers need this package and the same SIDEWALK_HOME)."
        ),
    ] = None,
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON.")] = False,
) -> None:
    """Score every scenario of a dataset with each planner and print the summary.

    Results are stored per (scenario, planner config); an interrupted run resumes where it
    stopped. The summary gives, per bag, the scenario count and the % of scenarios with
    Hausdorff ≤ 1 m (compliant, the paper's ε) and > 3 m (significant deviation).

    Example:  sidewalk evaluate --dataset demo-campus --planners move_base,cohan --jobs 2
    On a cluster:  sidewalk evaluate --dataset scand --planners move_base --scheduler tcp://head:8786
    """
    from server.eval.evaluate import EvaluateError
    from server.eval.executors import ExecutorError
    from server.eval.results import load_scores, summary_table
    from server.planners.registry import PlannerError
    from server.settings import get_settings

    try:
        specs = _planner_specs(planners, set_ or [], config)
    except PlannerError as exc:
        raise _fail(str(exc)) from exc
    engine = _db()
    t0 = time.perf_counter()
    try:
        outcomes = evaluate_with_progress(
            dataset, specs, engine=engine, home=get_settings().home, jobs=jobs, scheduler=scheduler
        )
    except (EvaluateError, PlannerError, ExecutorError, ValueError) as exc:
        raise _fail(str(exc)) from exc
    rows = load_scores(engine, dataset, [o.planner_config_id for o in outcomes])
    tables = [summary_table(rows, o.planner_config_id) for o in outcomes]
    if as_json:
        _print_json(
            {
                "dataset": dataset,
                "elapsed_s": time.perf_counter() - t0,
                "runs": [
                    {
                        "planner": o.planner,
                        "planner_config_id": o.planner_config_id,
                        "scored": o.n_scored,
                        "already_scored": o.n_already,
                    }
                    for o in outcomes
                ],
                "summary": _summary_json(tables),
            }
        )
        return
    print_summary(tables, dataset)
    if len(tables) > 1:
        print_comparison(tables, dataset)
    for o in outcomes:
        err.print(
            f"{o.planner}: {o.n_scored} scored, {o.n_already} already stored ({o.elapsed_s:.1f} s)",
            highlight=False,
        )


# ----------------------------------------------------------------------------------- planners
def _json_float(v: float | None) -> float | None:
    return None if v is None or not math.isfinite(v) else v


@app.command()
def plan(
    scenario: Annotated[int, typer.Option(help="Scenario id (see `sidewalk scenarios`).")],
    planner: Annotated[
        str, typer.Option(help="Planner name (see `sidewalk planners`).")
    ] = "straight_line",
    set_: Annotated[
        list[str] | None, typer.Option("--set", help="Parameter override key=value; repeatable.")
    ] = None,
    config: Annotated[Path | None, typer.Option(help="YAML/JSON planner parameters.")] = None,
    png: Annotated[
        Path | None,
        typer.Option(
            help="Write a bird's-eye view (PNG, or SVG by suffix): costmap, people, demonstration (green), plan (red)."
        ),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print JSON (the stable machine interface).")
    ] = False,
) -> None:
    """Run one planner on one scenario now (nothing is stored).

    JSON: {"scenario", "planner", "config_hash", "path_robot": [[x, y], ...] (robot frame at t),
    "hausdorff", "compliant", "duration_s", "failed"}. Example:

        sidewalk plan --scenario 42 --planner straight_line --json --png s42.png
    """
    from server.data.queries import load_scenario
    from server.eval.evaluate import score_path
    from server.planners.base import config_hash
    from server.planners.registry import PlannerError, make_planner

    try:
        [spec] = _planner_specs(planner, set_ or [], config)
        p = make_planner(spec.name, dict(spec.overrides), spec.config_file)
    except PlannerError as exc:
        raise _fail(str(exc)) from exc
    engine = _db()
    try:
        sc = load_scenario(engine, scenario)
    except LookupError as exc:
        raise _fail(str(exc)) from exc
    result = p.plan(sc)
    s = score_path(result.path_robot, sc.demo_robot)
    h = float(s["hausdorff"])  # type: ignore[arg-type]
    if png is not None:
        from server.eval.bev import render_bev

        render_bev(sc, {planner: result}, png, scores={planner: h})
    data = {
        "scenario": scenario,
        "planner": planner,
        "config_hash": config_hash(planner, p.config),
        "path_robot": np.asarray(result.path_robot).round(4).tolist(),
        "hausdorff": _json_float(h),
        "compliant": h <= 1.0,
        "duration_s": result.duration_s,
        "failed": len(result.path_robot) == 0,
        "synthetic": sc.synthetic,
    }
    if as_json:
        _print_json(data)
        return
    syn = " (SYNTHETIC data)" if sc.synthetic else ""
    out.print(
        f"{planner} on scenario {scenario}{syn}: {len(result.path_robot)} points, "
        f"Hausdorff {h:.3f} m ({'compliant' if h <= 1.0 else 'not compliant'}), "
        f"{result.duration_s * 1e3:.1f} ms" + (f"; view: {png}" if png else ""),
        highlight=False,
    )


@app.command()
def report(
    dataset: Annotated[str, typer.Option(help="Dataset name.")],
    out_dir: Annotated[Path, typer.Option("--out", help="Folder for the report (created).")],
    planners: Annotated[
        str | None, typer.Option(help="Only these planners (comma-separated); default all scored.")
    ] = None,
    eps: Annotated[float, typer.Option(help="Compliance threshold (m).")] = 1.0,
    deviation: Annotated[float, typer.Option(help="Significant-deviation threshold (m).")] = 3.0,
    learning: Annotated[
        bool,
        typer.Option(
            "--learning",
            help="Also the paper's second figure: move_base, bc and hybrid on the in-distribution test split and on --ood, side by side.",
        ),
    ] = False,
    ood: Annotated[
        str | None, typer.Option(help="Out-of-distribution dataset for --learning.")
    ] = None,
    split: Annotated[
        str, typer.Option(help="Learning split whose test bags are in-distribution (--learning).")
    ] = "default",
) -> None:
    """Write the case-study report: CDF figure (PNG, SVG), tables, per-scenario CSV and Parquet.

    The figure is the paper's: % of scenarios whose Hausdorff distance to the demonstration is
    below a threshold, one curve per planner. Everything is labelled SYNTHETIC when the data is.
    """
    from server.eval.report import write_report
    from server.eval.results import load_scores

    engine = _db()
    rows = load_scores(engine, dataset)
    if planners:
        keep = {p.strip() for p in planners.split(",") if p.strip()}
        rows = [r for r in rows if r.planner in keep]
    try:
        files = write_report(rows, dataset, out_dir, eps=eps, deviation=deviation)
    except ValueError as exc:
        raise _fail(str(exc)) from exc
    for f in files.files:
        out.print(str(f), highlight=False)
    if learning:
        from server.eval.learning_report import write_learning_report

        try:
            lr = write_learning_report(
                engine, dataset, ood, out_dir, split=split, eps=eps, deviation=deviation
            )
        except ValueError as exc:
            raise _fail(str(exc)) from exc
        for f in lr.files:
            out.print(str(f), highlight=False)
    if files.synthetic:
        err.print("note: SYNTHETIC data (generated bags); the report says so.", highlight=False)


# -------------------------------------------------------------------------------- learning
@app.command()
def train(
    kind: Annotated[
        str,
        typer.Argument(
            help="'bc' (behaviour cloning), 'classifier' (is move_base compliant here?) or 'hybrid' (BC on the non-compliant subset, bundled with a classifier)."
        ),
    ],
    dataset: Annotated[
        str, typer.Option(help="Dataset to train on (split by bag into train/val/test).")
    ],
    name: Annotated[
        str | None, typer.Option(help="Checkpoint name (default <kind>-<dataset>-<config hash>).")
    ] = None,
    ood: Annotated[
        str | None,
        typer.Option(help="Out-of-distribution dataset to report metrics on (e.g. a lab family)."),
    ] = None,
    split: Annotated[
        str, typer.Option(help="Name of the by-bag split (created on first use).")
    ] = "default",
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="Training parameter key=value (e.g. epochs=20, loss=soft_hausdorff, bev.resolution_m=0.05); repeatable.",
        ),
    ] = None,
    config: Annotated[Path | None, typer.Option(help="YAML/JSON training parameters.")] = None,
    resume: Annotated[
        bool, typer.Option(help="Continue an interrupted run with the same name and parameters.")
    ] = True,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print the checkpoint record as JSON.")
    ] = False,
) -> None:
    """Train a learned planner and register its checkpoint.

    The classifier's labels are c_t = 1 iff the stored move_base Hausdorff ≤ ε (1 m), so run
    `sidewalk evaluate --dataset NAME --planners move_base` first. Splits are by bag with a
    fixed seed and stored with the dataset; training stops early on the validation loss and
    resumes from its last epoch when interrupted. Example:

        sidewalk train classifier --dataset demo-campus --ood demo-lab
    """
    import yaml

    from server.learn.train import KINDS, TrainConfig, TrainError, train_model
    from server.planners.registry import PlannerError, apply_overrides, flat_params, parse_set
    from server.settings import get_settings

    if kind not in KINDS:
        raise _fail(f"KIND must be one of {', '.join(KINDS)} (got '{kind}')")
    try:
        params: dict[str, Any] = {}
        if config is not None:
            loaded = yaml.safe_load(config.read_text()) or {}
            if not isinstance(loaded, dict):
                raise PlannerError(f"{config}: expected a mapping of parameter: value")
            params.update(loaded)
        params.update(parse_set(set_ or []))
        if ood:
            params["ood_dataset"] = ood
        cfg = apply_overrides(TrainConfig(), flat_params(params), "train")
    except (PlannerError, OSError, yaml.YAMLError) as exc:
        raise _fail(str(exc)) from exc
    engine = _db()
    with _progress() as prog:
        tasks: dict[str, Any] = {}

        def on_event(ev: Any) -> None:
            key = "cache" if ev.stage == "cache" else f"{ev.kind} epoch"
            if ev.stage == "cache":
                if key not in tasks:
                    tasks[key] = prog.add_task("build BEV cache", total=max(ev.total, 1))
                prog.update(tasks[key], completed=ev.done)
            elif ev.stage == "batch":
                label = f"train {ev.kind} epoch {ev.epoch}/{ev.n_epochs}"
                if key not in tasks:
                    tasks[key] = prog.add_task(label, total=max(ev.n_batches, 1))
                prog.update(
                    tasks[key], description=label, completed=ev.batch, total=max(ev.n_batches, 1)
                )
            elif ev.stage == "epoch" and ev.val_loss is not None:
                err.print(
                    f"{ev.kind} epoch {ev.epoch}: train loss {ev.loss:.4f}, "
                    f"val loss {ev.val_loss:.4f}",
                    highlight=False,
                )

        try:
            ckpt = train_model(
                kind,
                engine=engine,
                home=get_settings().home,
                dataset=dataset,  # type: ignore[arg-type]
                name=name,
                config=cfg,
                split=split,
                progress=on_event,
                resume=resume,
            )
        except (TrainError, ValueError, LookupError) as exc:
            raise _fail(str(exc)) from exc
    record = {
        "id": ckpt.id,
        "name": ckpt.name,
        "kind": ckpt.kind,
        "path": ckpt.path,
        "metrics": ckpt.metrics,
    }
    if as_json:
        sys.stdout.write(json.dumps(record, default=str) + "\n")
        return
    out.print(
        f"checkpoint {ckpt.name} (id {ckpt.id}) → $SIDEWALK_HOME/{ckpt.path}", highlight=False
    )
    out.print_json(json.dumps(ckpt.metrics, default=str))


@app.command()
def checkpoints(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """List the registered checkpoints (planners load them by name or id)."""
    from sqlmodel import Session, select

    from server.db.models import Checkpoint, Dataset

    engine = _db()
    with Session(engine) as session:
        rows = session.exec(select(Checkpoint, Dataset.name).join(Dataset)).all()
    items = [
        {
            "id": c.id,
            "name": c.name,
            "kind": c.kind,
            "dataset": d,
            "path": c.path,
            "created_at": c.created_at.isoformat(),
            "code_version": c.code_version,
        }
        for c, d in rows
    ]
    if as_json:
        _print_json(items)
        return
    table = Table(title="checkpoints")
    for col_name in ("id", "name", "kind", "dataset", "created"):
        table.add_column(col_name, overflow="fold")
    for i in items:
        table.add_row(str(i["id"]), i["name"], i["kind"], i["dataset"], i["created_at"][:19])
    out.print(table)


@app.command()
def playback(
    bag: Annotated[int, typer.Option(help="Bag id (see `sidewalk scenarios --json`: bag_id).")],
    planner: Annotated[
        str, typer.Option(help="A switching planner that votes (hybrid).")
    ] = "hybrid",
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="Planner parameter key=value, e.g. checkpoint=hybrid-demo-campus-…; repeatable.",
        ),
    ] = None,
    window_n: Annotated[int, typer.Option(help="Hysteresis: votes over the past n steps.")] = 5,
    vote_threshold: Annotated[
        float,
        typer.Option(help="Hysteresis: share r of the window needed to switch (0.5 < r ≤ 1)."),
    ] = 0.6,
    safety_distance: Annotated[
        float,
        typer.Option(
            help="Safety override: within p metres of an obstacle use the geometric planner…"
        ),
    ] = 0.5,
    safety_hold: Annotated[float, typer.Option(help="…for the next t seconds.")] = 2.0,
    as_json: Annotated[bool, typer.Option("--json", help="Print the run summary as JSON.")] = False,
) -> None:
    """Play a bag's consecutive scenarios through a switching planner with hysteresis voting
    and the safety override, and record which planner was active when (stored for review)."""
    from server.learn.playback import PlaybackError, playback_summary
    from server.learn.playback import playback as run_playback
    from server.learn.switching import SwitchingConfig
    from server.planners.registry import PlannerError, parse_set
    from server.settings import get_settings

    try:
        sw = SwitchingConfig(
            window_n=window_n,
            vote_threshold_r=vote_threshold,
            safety_distance_m=safety_distance,
            safety_hold_s=safety_hold,
        )
        overrides = parse_set(set_ or [])
    except (ValueError, PlannerError) as exc:
        raise _fail(str(exc)) from exc
    engine = _db()
    with _progress() as prog:
        task = prog.add_task(f"playback bag {bag} with {planner}", total=1)

        def on_progress(done: int, total: int) -> None:
            prog.update(task, completed=done, total=max(total, 1))

        try:
            run_id = run_playback(
                engine,
                get_settings().home,
                bag,
                planner=planner,
                overrides=overrides,
                switching=sw,
                progress=on_progress,
            )
        except (PlaybackError, PlannerError, ValueError, LookupError) as exc:
            raise _fail(str(exc)) from exc
    summary = playback_summary(engine, run_id)
    if as_json:
        sys.stdout.write(json.dumps({"run_id": run_id, **summary}, default=str) + "\n")
        return
    out.print(
        f"playback run {run_id}: {summary['n_steps']} steps, "
        f"{summary['n_switches']} switches, {summary['n_override_steps']} override steps",
        highlight=False,
    )
    out.print_json(json.dumps(summary.get("per_planner", {}), default=str))


@app.command("planners")
def planners_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """List the planners found through the `sidewalk.planners` entry-point group, with parameters."""
    from server.planners.registry import available_planners, parameter_table

    found = available_planners()
    if as_json:
        _print_json(
            {
                n: {
                    "class": f"{c.__module__}.{c.__qualname__}",
                    "doc": (c.__doc__ or "").strip(),
                    "parameters": parameter_table(c),
                }
                for n, c in found.items()
            }
        )
        return
    for name, cls in found.items():
        table = Table(title=f"{name} — {(cls.__doc__ or '').strip().splitlines()[0]}")
        for c in ("parameter", "type", "default"):
            table.add_column(c)
        for p in parameter_table(cls):
            table.add_row(p["name"], p["type"], repr(p["default"]))
        out.print(table)


# ----------------------------------------------------------------------------------------- db
@db_app.command("upgrade")
def db_upgrade(revision: Annotated[str, typer.Argument(help="Target revision.")] = "head") -> None:
    """Apply migrations up to REVISION (default: head)."""
    from server.db import migrate

    migrate.upgrade(revision)
    out.print(f"database at revision {migrate.current()}")


@db_app.command("downgrade")
def db_downgrade(
    revision: Annotated[
        str, typer.Argument(help="Target revision ('-1', 'base', or an id).")
    ] = "-1",
) -> None:
    """Revert migrations down to REVISION (default: one step)."""
    from server.db import migrate

    migrate.downgrade(revision)
    out.print(f"database at revision {migrate.current()}")


@db_app.command("current")
def db_current() -> None:
    """Print the database URL in force and its revision."""
    from server.db import migrate
    from server.settings import get_settings

    out.print(f"{get_settings().db_url}: revision {migrate.current()}", highlight=False)


# ------------------------------------------------------------------------ api: serve, token
token_app = typer.Typer(
    help="Bearer tokens of the REST API (roles: viewer < experimenter < admin).",
    no_args_is_help=True,
)
app.add_typer(token_app, name="token")


@app.command()
def serve(
    host: Annotated[
        str | None,
        typer.Option(
            help="Address to bind (default $SIDEWALK_API_HOST or 127.0.0.1); reads need a token off loopback."
        ),
    ] = None,
    port: Annotated[
        int | None, typer.Option(help="Port (default $SIDEWALK_API_PORT or 8000).")
    ] = None,
    workers: Annotated[
        int | None,
        typer.Option(
            min=1,
            help="Processes per batch job (default $SIDEWALK_JOBS_WORKERS, else one per core).",
        ),
    ] = None,
    scheduler: Annotated[
        str | None,
        typer.Option(
            help="Run batch jobs on a Dask cluster (default $SIDEWALK_JOBS_SCHEDULER), e.g. tcp://head:8786."
        ),
    ] = None,
) -> None:
    """Start the REST API (FastAPI + uvicorn); the database is migrated on start-up.

    Batch jobs (POST /jobs, POST /datasets/import) run inside this server, at most
    $SIDEWALK_JOBS_MAX_CONCURRENT at once; jobs of a server that was killed are resumed.

    Example:  sidewalk serve --host 127.0.0.1 --port 8000   (then open /docs)
    """
    import uvicorn

    from server.api.config import ApiSettings
    from server.api.main import create_app

    base = ApiSettings.from_settings()
    settings = base.model_copy(
        update={
            k: v
            for k, v in {
                "host": host,
                "port": port,
                "jobs_workers": workers,
                "jobs_scheduler": scheduler,
            }.items()
            if v is not None
        }
    )
    uvicorn.run(create_app(settings), host=settings.host, port=settings.port)


@token_app.command("create")
def token_create(
    name: Annotated[str, typer.Option(help="Unique name of the token (who or what uses it).")],
    role: Annotated[str, typer.Option(help="viewer | experimenter | admin")] = "viewer",
) -> None:
    """Create a token and print it ONCE (only its SHA-256 is stored).

    Example:  sidewalk token create --name ci --role experimenter
    """
    from sqlmodel import Session

    from server.api.security import create_token

    with Session(_db()) as session:
        try:
            _row, token = create_token(session, name=name, role=role)
        except ValueError as exc:
            raise _fail(str(exc)) from exc
    err.print(f"token '{name}' ({role}) created; it is shown only now:", highlight=False)
    sys.stdout.write(token + "\n")


@token_app.command("list")
def token_list(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """List tokens (names, roles, dates; never the tokens)."""
    from sqlmodel import Session

    from server.api.security import list_tokens

    with Session(_db()) as session:
        rows = [
            {
                "name": t.name,
                "role": t.role,
                "created_at": t.created_at.isoformat(),
                "last_used_at": t.last_used_at.isoformat() if t.last_used_at else None,
                "revoked": t.revoked,
            }
            for t in list_tokens(session)
        ]
    if as_json:
        _print_json(rows)
        return
    table = Table(title="API tokens")
    for c in ("name", "role", "created_at", "last_used_at", "revoked"):
        table.add_column(c)
    for r in rows:
        table.add_row(
            *(str(r[c]) for c in ("name", "role", "created_at", "last_used_at", "revoked"))
        )
    out.print(table)


@token_app.command("revoke")
def token_revoke(name: Annotated[str, typer.Option(help="Name of the token to revoke.")]) -> None:
    """Revoke a token by name (it stops working at once)."""
    from sqlmodel import Session

    from server.api.security import revoke_token

    with Session(_db()) as session:
        try:
            revoke_token(session, name)
        except LookupError as exc:
            raise _fail(str(exc)) from exc
    out.print(f"token '{name}' revoked", highlight=False)


from server.demo import demo  # noqa: E402  (registers `sidewalk demo`)

app.command()(demo)
