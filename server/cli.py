"""The ``sidewalk`` command: a stable machine interface (``--json``) and a teaching ``--help``.

Each command parses its options, calls one use case (``server.usecases``) and formats the
result. A use case refuses bad input with a ``server.usecases.errors`` class; ``EXIT_CODES``
below is the one place those become an exit code and a one-line ``error:`` message on stderr
(``--debug`` adds the traceback).
"""

from __future__ import annotations

import json
import sys
import traceback
from pathlib import Path
from typing import Annotated, Any

import typer
from rich.markup import escape
from rich.table import Table
from typer.core import TyperGroup

from server import console
from server.console import err, out, print_json
from server.settings import SettingsError
from server.usecases import errors as usecase
from server.usecases.errors import InvalidInput

# README: 0 success, 1 some input failed (or a resource is unavailable: retry may work),
# 2 bad usage or arguments (the request itself must change). First match wins.
EXIT_CODES: tuple[tuple[type[BaseException], int], ...] = (
    (usecase.Busy, 1),
    (usecase.Unavailable, 1),
    (usecase.UseCaseError, 2),  # NotFound, InvalidInput, Conflict, Forbidden
    (SettingsError, 2),  # a SIDEWALK_* variable Sidewalk cannot use
    (OSError, 1),  # a file or folder that cannot be read or written
)
_DEBUG = "sidewalk.debug"  # click context meta key: --debug given


def exit_code(exc: BaseException) -> int | None:
    """The exit code of a user error (None: not a user error, a bug to show in full)."""
    return next((code for cls, code in EXIT_CODES if isinstance(exc, cls)), None)


def _message(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.filename}: {exc.strerror or exc}"
    return str(exc) or type(exc).__name__


class SidewalkGroup(TyperGroup):
    """The root command: user errors from any subcommand end as one line and an exit code."""

    def invoke(self, ctx: Any) -> Any:  # typer's (vendored click) Context
        try:
            return super().invoke(ctx)
        except Exception as exc:  # typer.Exit and usage errors are no EXIT_CODES class
            code = exit_code(exc)
            if code is None:
                raise
            if ctx.meta.get(_DEBUG):
                traceback.print_exception(exc, file=sys.stderr)
            console.error(_message(exc))
            raise typer.Exit(code) from None


app = typer.Typer(
    name="sidewalk",
    cls=SidewalkGroup,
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


@app.callback()
def main(
    ctx: typer.Context,
    debug: Annotated[
        bool,
        typer.Option(
            "--debug",
            envvar="SIDEWALK_DEBUG",
            help="On an error, show the traceback too (for bug reports).",
        ),
    ] = False,
) -> None:
    """Sidewalk: does a planner drive like a human?"""
    ctx.meta[_DEBUG] = debug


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
        raise InvalidInput(f"--family must be 'campus' or 'lab' (got '{family}')")
    if robot not in ("jackal", "spot"):
        raise InvalidInput(f"--robot must be 'jackal' or 'spot' (got '{robot}')")
    with console.progress() as prog:
        task = prog.add_task(f"generate {family}/{robot} (synthetic)", total=1000)
        try:
            paths = run_generate(
                outdir,
                family=family,
                robot=robot,
                bags=bags,
                seconds=seconds,
                seed=seed,
                lidar_h_res_deg=lidar_res_deg,
                camera=camera,
                first_id=first_id,
                progress=lambda f: prog.update(task, completed=int(f * 1000)),
            )
        except ValueError as exc:
            raise InvalidInput(str(exc)) from exc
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
        raise InvalidInput(
            f"--lidar-extrinsics expects 'x,y,z,roll,pitch,yaw' (m and degrees), got {text!r}"
        )
    x, y, z, roll, pitch, yaw = vals
    return Extrinsics((x, y, z), (roll, pitch, yaw))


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
    from server.usecases.database import open_database
    from server.usecases.ingest import IngestProgress, ingest_options, ingest_paths

    opts, tmap = ingest_options(
        robot=robot,
        topic_map_path=topic_map,
        lidar_extrinsics=_parse_extrinsics(lidar_extrinsics),
        history_s=history_s,
        goal_m=goal_m,
        stride_s=stride_s,
        tags_csv=tags,
        situations_csv=situations,
    )
    for p in paths:
        if not p.exists():
            err.print(
                f"[red]failed[/] {escape(str(p))}: no such file or folder",
                highlight=False,
                soft_wrap=True,
            )
    engine = open_database()
    with console.progress() as prog:
        tasks: dict[int, Any] = {}

        def on_progress(p: IngestProgress) -> None:
            if p.index not in tasks:
                tasks[p.index] = prog.add_task(f"ingest {p.bag.name}", total=1000)
            prog.update(tasks[p.index], completed=int(p.fraction * 1000))
            o = p.outcome
            if o is None:
                return
            if o.status == "failed":
                err.print(f"[red]failed[/] {escape(o.message)}", highlight=False, soft_wrap=True)
            for w in o.warnings:
                err.print(
                    f"[yellow]warning[/] {escape(f'{p.bag}: {w}')}",
                    highlight=False,
                    soft_wrap=True,
                )

        report = ingest_paths(
            engine, paths, dataset, options=opts, topic_map=tmap, progress=on_progress
        )
    if as_json:
        for o in report.outcomes:
            print_json(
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
        for p in report.missing:
            print_json(
                {"path": str(p), "status": "failed", "message": f"{p}: no such file or folder"}
            )
    else:
        table = Table(title=f"ingest → dataset '{dataset}'")
        for c in ("bag", "status", "robot", "scenarios", "note"):
            table.add_column(c, overflow="fold")
        for o in report.outcomes:
            table.add_row(
                o.path.name,
                o.status,
                o.robot or "",
                str(o.n_scenarios),
                o.message or "; ".join(o.warnings),
            )
        out.print(table)
    if not report.ok:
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
    from sqlmodel import Session

    from server.usecases.database import open_database
    from server.usecases.scenarios import list_scenarios

    with Session(open_database()) as session:
        items = list_scenarios(
            session, dataset=dataset, bag=bag, label=label, limit=limit, with_demo=True
        ).items
    if as_json:
        print_json(items)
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
    eps: Annotated[
        float | None,
        typer.Option(min=0.0, help="Compliance threshold ε (m; default $SIDEWALK_EPS_M, else 1)."),
    ] = None,
) -> None:
    """Score a path you planned elsewhere against a scenario's demonstration; prints JSON.

    Output: {"scenario": id, "hausdorff": m, "compliant": bool, "frechet": m, "ade": m,
    "fde": m, "eps": m}. Only "hausdorff" is the paper's metric; the others are secondary.
    """
    from server.usecases.database import open_database
    from server.usecases.evaluation import check_path, score_path

    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise InvalidInput(f"{path}: cannot read JSON ({exc})") from exc
    xy = check_path(data, str(path))
    print_json(score_path(open_database(), scenario, xy, eps_m=eps))


# ----------------------------------------------------------------------------------- evaluate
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
    from server.usecases.database import open_database
    from server.usecases.evaluation import run_json
    from server.usecases.planning import planner_specs

    specs = planner_specs(planners, set_ or [], config)
    run = console.evaluate_with_progress(
        open_database(), dataset, specs, jobs=jobs, scheduler=scheduler
    )
    if as_json:
        print_json(run_json(run))
        return
    console.print_summary(run.tables, dataset)
    if len(run.tables) > 1:
        console.print_comparison(run.tables, dataset)
    for o in run.outcomes:
        err.print(
            f"{o.planner}: {o.n_scored} scored, {o.n_already} already stored ({o.elapsed_s:.1f} s)",
            highlight=False,
        )


# ----------------------------------------------------------------------------------- planners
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
    "hausdorff", "compliant", "duration_s", "status" ("ok" | "partial" | "failed"), "reason",
    "failed", "checkpoint" (bc / hybrid: the checkpoint used; without --set checkpoint=NAME
    the newest of the scenario's dataset, named on stderr)}. A failed plan has "hausdorff": null
    and is never compliant. Example:

        sidewalk plan --scenario 42 --planner straight_line --json --png s42.png
    """
    from server.usecases.database import open_database
    from server.usecases.planning import plan_scenario, planner_specs

    [spec] = planner_specs(planner, set_ or [], config)
    result = plan_scenario(
        open_database(), spec.name, scenario, dict(spec.overrides), config_file=config, png=png
    )
    data = {"scenario": result.pop("scenario_id"), **result}
    used = data.get("checkpoint")
    if used and used["selected"] != "parameter":  # say which one the default picked
        err.print(f"{planner}: using {escape(used['description'])}", highlight=False)
    if as_json:
        print_json(data)
        return
    syn = " (SYNTHETIC data)" if data["synthetic"] else ""
    flag = "" if data["status"] == "ok" else f" [{data['status']}: {escape(data['reason'])}]"
    h = data["hausdorff"]
    shown = "∞ (no path)" if h is None else f"{h:.3f} m"
    out.print(
        f"{planner} on scenario {scenario}{syn}: {len(data['path_robot'])} points{flag}, "
        f"Hausdorff {shown} ({'compliant' if data['compliant'] else 'not compliant'}), "
        f"{data['duration_s'] * 1e3:.1f} ms" + (f"; view: {png}" if png else ""),
        highlight=False,
    )


@app.command()
def report(
    dataset: Annotated[str, typer.Option(help="Dataset name.")],
    out_dir: Annotated[Path, typer.Option("--out", help="Folder for the report (created).")],
    planners: Annotated[
        str | None, typer.Option(help="Only these planners (comma-separated); default all scored.")
    ] = None,
    eps: Annotated[
        float | None,
        typer.Option(help="Compliance threshold ε (m; default $SIDEWALK_EPS_M, else 1)."),
    ] = None,
    deviation: Annotated[
        float | None,
        typer.Option(
            help="Significant-deviation threshold (m; default $SIDEWALK_DEVIATION_M, else 3)."
        ),
    ] = None,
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
    from server.usecases.database import open_database
    from server.usecases.reports import write_dataset_report, write_learning_figure

    engine = open_database()
    keep = [p.strip() for p in planners.split(",") if p.strip()] if planners else None
    files = write_dataset_report(
        engine, dataset, out_dir, planners=keep, eps_m=eps, deviation_m=deviation
    )
    for f in files.files:
        out.print(str(f), highlight=False)
    if learning:
        lr = write_learning_figure(
            engine, dataset, ood, out_dir, split=split, eps_m=eps, deviation_m=deviation
        )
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

    The classifier's labels are c_t = 1 iff the stored move_base Hausdorff ≤ ε (1 m unless
    $SIDEWALK_EPS_M or --set epsilon_m say otherwise), so run
    `sidewalk evaluate --dataset NAME --planners move_base` first. Splits are by bag with a
    fixed seed and stored with the dataset; training stops early on the validation loss and
    resumes from its last epoch when interrupted. Example:

        sidewalk train classifier --dataset demo-campus --ood demo-lab
    """
    from server.learn.train import KINDS
    from server.usecases.database import open_database
    from server.usecases.training import train as run_train
    from server.usecases.training import training_config

    if kind not in KINDS:
        raise InvalidInput(f"KIND must be one of {', '.join(KINDS)} (got '{kind}')")
    cfg = training_config({"ood_dataset": ood} if ood else None, set_ or [], config)
    engine = open_database()
    with console.progress() as prog:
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

        record = run_train(
            engine,
            kind,
            dataset,
            config=cfg,
            name=name,
            split=split,
            resume=resume,
            progress=on_event,
        )
    if as_json:
        sys.stdout.write(json.dumps(record, default=str) + "\n")
        return
    out.print(
        f"checkpoint {record['name']} (id {record['id']}) → $SIDEWALK_HOME/{record['path']}",
        highlight=False,
    )
    out.print_json(json.dumps(record["metrics"], default=str))


@app.command()
def checkpoints(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """List the registered checkpoints (planners load them by name or id)."""
    from server.usecases.database import open_database
    from server.usecases.training import list_checkpoints

    items = list_checkpoints(open_database())
    if as_json:
        print_json(items)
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
    from server.planners.registry import PlannerError, parse_set
    from server.usecases.database import open_database
    from server.usecases.playback import play_bag, switching_config

    sw = switching_config(
        window_n=window_n,
        vote_threshold=vote_threshold,
        safety_distance_m=safety_distance,
        safety_hold_s=safety_hold,
    )
    try:
        overrides = parse_set(set_ or [])
    except PlannerError as exc:
        raise InvalidInput(str(exc)) from exc
    engine = open_database()
    with console.progress() as prog:
        tasks: list[Any] = []

        def on_progress(done: int, total: int) -> None:
            if not tasks:
                tasks.append(prog.add_task(f"playback bag {bag} with {planner}", total=1))
            prog.update(tasks[0], completed=done, total=max(total, 1))

        summary = play_bag(
            engine, bag, planner=planner, params=overrides, switching=sw, progress=on_progress
        )
    if as_json:
        sys.stdout.write(json.dumps(summary, default=str) + "\n")
        return
    out.print(
        f"playback run {summary['run_id']}: {summary['n_steps']} steps, "
        f"{summary['n_switches']} switches, {summary['n_override_steps']} override steps",
        highlight=False,
    )
    out.print_json(json.dumps(summary.get("per_planner", {}), default=str))


@app.command("planners")
def planners_cmd(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """List the planners found through the `sidewalk.planners` entry-point group, with parameters."""
    from server.usecases.planning import list_planners

    found = list_planners()
    if as_json:
        print_json({p["name"]: {k: p[k] for k in ("class", "doc", "parameters")} for p in found})
        return
    for p in found:
        table = Table(title=f"{p['name']} — {(p['doc'] or '').splitlines()[0] if p['doc'] else ''}")
        for c in ("parameter", "type", "default"):
            table.add_column(c)
        for row in p["parameters"]:
            table.add_row(row["name"], row["type"], repr(row["default"]))
        out.print(table)


# ----------------------------------------------------------------------------------------- db
@db_app.command("upgrade")
def db_upgrade(revision: Annotated[str, typer.Argument(help="Target revision.")] = "head") -> None:
    """Apply migrations up to REVISION (default: head)."""
    from server.usecases import database

    out.print(f"database at revision {database.upgrade(revision)}")


@db_app.command("downgrade")
def db_downgrade(
    revision: Annotated[
        str, typer.Argument(help="Target revision ('-1', 'base', or an id).")
    ] = "-1",
) -> None:
    """Revert migrations down to REVISION (default: one step)."""
    from server.usecases import database

    out.print(f"database at revision {database.downgrade(revision)}")


@db_app.command("current")
def db_current() -> None:
    """Print the database URL in force and its revision."""
    from server.usecases import database

    url, revision = database.current()
    out.print(f"{url}: revision {revision}", highlight=False)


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

    Example:  sidewalk serve --host 127.0.0.1 --port 8000   (then open /api/v1/docs)
    """
    from server.api.serve import serve as run_server
    from server.api.serve import serve_settings

    run_server(serve_settings(host=host, port=port, workers=workers, scheduler=scheduler))


@token_app.command("create")
def token_create(
    name: Annotated[str, typer.Option(help="Unique name of the token (who or what uses it).")],
    role: Annotated[str, typer.Option(help="viewer | experimenter | admin")] = "viewer",
) -> None:
    """Create a token and print it ONCE (only its SHA-256 is stored).

    Example:  sidewalk token create --name ci --role experimenter
    """
    from sqlmodel import Session

    from server.usecases.database import open_database
    from server.usecases.tokens import create_token

    with Session(open_database()) as session:
        _row, token = create_token(session, name=name, role=role)
    err.print(f"token '{name}' ({role}) created; it is shown only now:", highlight=False)
    sys.stdout.write(token + "\n")


@token_app.command("list")
def token_list(
    as_json: Annotated[bool, typer.Option("--json", help="Print JSON.")] = False,
) -> None:
    """List tokens (names, roles, dates; never the tokens)."""
    from sqlmodel import Session

    from server.usecases.database import open_database
    from server.usecases.tokens import list_tokens, token_dict

    with Session(open_database()) as session:
        rows = [token_dict(t) for t in list_tokens(session)]
    rows = [
        {
            "name": r["name"],
            "role": r["role"],
            "created_at": r["created_at"].isoformat(),
            "last_used_at": r["last_used_at"].isoformat() if r["last_used_at"] else None,
            "revoked": r["revoked"],
        }
        for r in rows
    ]
    if as_json:
        print_json(rows)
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

    from server.usecases.database import open_database
    from server.usecases.tokens import revoke_token

    with Session(open_database()) as session:
        revoke_token(session, name)
    out.print(f"token '{name}' revoked", highlight=False)


from server.demo import demo  # noqa: E402  (registers `sidewalk demo`)

app.command()(demo)

from server.viz.live3d import view3d  # noqa: E402  (registers `sidewalk view3d`)

app.command("view3d")(view3d)
