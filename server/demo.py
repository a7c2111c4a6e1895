"""``sidewalk demo``: the README's command 1 on the embedded default data.

Generates the synthetic campus (and the indoor lab, the out-of-distribution family) if absent,
ingests it, scores the planners and prints the summary.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from rich.markup import escape
from rich.table import Table
from sqlalchemy.engine import Engine

from server.console import err, evaluate_with_progress, out, print_comparison, print_summary
from server.console import progress as progress_bars

if TYPE_CHECKING:
    from server.sim.config import FamilyName, RobotName

# (family, robot, bags, seed, first bag id): 3 Jackal and 3 Spot campus bags, 2 lab bags.
DEMO_PLAN: tuple[tuple[FamilyName, RobotName, int, int, int], ...] = (
    ("campus", "jackal", 3, 1, 1),
    ("campus", "spot", 3, 2, 21),
    ("lab", "jackal", 1, 3, 87),
    ("lab", "spot", 1, 4, 96),
)


DEMO_PLANNERS = "straight_line,move_base,move_base_social,human_aware,cohan"


def demo(
    seconds: Annotated[float, typer.Option(help="Duration of each generated bag (s).")] = 150.0,
    jobs: Annotated[int, typer.Option(min=1, help="Worker processes for evaluation.")] = 2,
    planners: Annotated[str, typer.Option(help="Geometric planners to score.")] = DEMO_PLANNERS,
    learning: Annotated[
        bool,
        typer.Option(help="Train bc, classifier and hybrid and add the paper's second figure."),
    ] = True,
    serve: Annotated[
        bool,
        typer.Option(
            help="End by serving the REST API on $SIDEWALK_API_HOST:$SIDEWALK_API_PORT "
            "(127.0.0.1:8000) until Ctrl-C; --no-serve just exits."
        ),
    ] = True,
) -> None:
    """Run the whole pipeline on the SYNTHETIC demo campus (generated into $SIDEWALK_HOME/demo).

    1. generates the bags if absent; 2. ingests them into 'demo-campus' and 'demo-lab';
    3. scores the planners (the paper's four geometric systems and the straight-line
    baseline) and writes the report (CDF figure, tables, CSV, Parquet) to
    $SIDEWALK_HOME/report/<dataset>/; 4. trains the classifier, BC and the hybrid on
    demo-campus (split by bag), scores bc and hybrid on both datasets and writes the paper's
    second figure to $SIDEWALK_HOME/report/learning/. Re-running reuses everything stored.
    5. serves the REST API (see /api/v1/docs) unless --no-serve.
    """
    from server.eval.evaluate import PlannerSpec
    from server.settings import get_settings
    from server.sim.generate import generate
    from server.usecases.database import open_database, shown_url
    from server.usecases.ingest import IngestProgress, ingest_paths
    from server.usecases.reports import write_dataset_report

    home = get_settings().home
    demo_dir = get_settings().demo_dir
    engine = open_database()
    with progress_bars() as prog:
        for family, robot, n, seed, first_id in DEMO_PLAN:
            folder = demo_dir / family
            marker = folder / f".done-{robot}-{n}-{seed}-{seconds:g}"
            if marker.exists():
                continue
            task = prog.add_task(f"generate {family}/{robot} (synthetic)", total=1000)
            generate(
                folder,
                family=family,
                robot=robot,
                bags=n,
                seconds=seconds,
                seed=seed,
                first_id=first_id,
                progress=lambda f, task=task: prog.update(task, completed=int(f * 1000)),
            )
            prog.update(task, completed=1000)
            marker.touch()
    failed = False
    specs = [PlannerSpec(p.strip()) for p in planners.split(",") if p.strip()]
    for dataset in ("demo-campus", "demo-lab"):
        with progress_bars() as prog:
            task = prog.add_task(f"ingest {dataset}", total=None)

            def on_bag(p: IngestProgress, prog: Any = prog, task: Any = task) -> None:
                prog.update(task, total=p.n_bags, completed=p.index + p.fraction)
                if p.outcome is not None and p.outcome.status == "failed":
                    err.print(
                        f"[red]failed[/] {escape(p.outcome.message)}",
                        highlight=False,
                        soft_wrap=True,
                    )

            report = ingest_paths(
                engine, [demo_dir / dataset.removeprefix("demo-")], dataset, progress=on_bag
            )
        failed = failed or not report.ok
        run = evaluate_with_progress(engine, dataset, specs, jobs=jobs)
        print_summary(run.tables, dataset, labels=False)
        print_comparison(run.tables, dataset)
        files = write_dataset_report(engine, dataset, home / "report" / dataset)
        out.print(
            f"report: {files.folder} (cdf.png, summary.md, scores.parquet, ...)", highlight=False
        )
    if learning:
        _learning_stage(engine, home=home, jobs=jobs)
    out.print(
        f"Data: {demo_dir} (SYNTHETIC, generated by Sidewalk). "
        f"Database: {shown_url(get_settings().db_url)}",
        highlight=False,
    )
    if failed:
        raise typer.Exit(1)
    if serve:
        _serve()


def _learning_stage(engine: Engine, *, home: Path, jobs: int) -> None:
    """Train on demo-campus, score bc and hybrid on both datasets, write the second figure."""
    from server.eval.evaluate import PlannerSpec
    from server.usecases.reports import thresholds, write_learning_figure
    from server.usecases.training import train, training_config

    config = training_config({"ood_dataset": "demo-lab"})
    names: dict[str, str] = {}
    for kind in ("classifier", "bc", "hybrid"):
        with progress_bars() as prog:
            task = prog.add_task(f"train {kind} on demo-campus", total=1)

            def on_event(ev: Any, task: Any = task, prog: Any = prog) -> None:
                if ev.stage == "batch":
                    prog.update(
                        task,
                        total=max(ev.n_batches * ev.n_epochs, 1),
                        completed=(ev.epoch - 1) * ev.n_batches + ev.batch,
                        description=f"train {ev.kind} epoch {ev.epoch}",
                    )

            record = train(engine, kind, "demo-campus", config=config, progress=on_event)
            prog.update(task, completed=prog.tasks[0].total)
        names[kind] = record["name"]
        out.print(f"checkpoint {record['name']}", highlight=False)
    specs = [
        PlannerSpec("bc", (("checkpoint", names["bc"]),)),
        PlannerSpec("hybrid", (("checkpoint", names["hybrid"]),)),
    ]
    for dataset in ("demo-campus", "demo-lab"):
        run = evaluate_with_progress(engine, dataset, specs, jobs=jobs)
        print_comparison(run.tables, dataset)
    report = write_learning_figure(engine, "demo-campus", "demo-lab", home / "report" / "learning")
    syn = " — SYNTHETIC data" if report.synthetic else ""
    eps, deviation = thresholds(None, None)
    table = Table(title=f"move_base vs bc vs hybrid{syn}")
    for c in ("split", "planner", "scenarios", f"% ≤ {eps:g} m", f"% > {deviation:g} m"):
        table.add_column(c, justify="left" if c in ("split", "planner") else "right")
    for split_name, per in report.table.items():
        for planner, (n, comp, dev) in per.items():
            table.add_row(split_name, planner, str(n), f"{comp:.1f}", f"{dev:.1f}")
    out.print(table)
    out.print(f"learning report: {report.files[0].parent} (learning_cdf.png, ...)", highlight=False)


def _serve() -> None:
    from server.api.serve import serve, serve_settings

    settings = serve_settings()
    out.print(
        f"\nserving the dashboard on http://{settings.host}:{settings.port}/ and the REST API "
        "under /api/v1 (docs: /api/v1/docs); "
        "Ctrl-C stops it. Writes need a token: `sidewalk token create --name me --role admin`.",
        highlight=False,
    )
    serve(settings)
