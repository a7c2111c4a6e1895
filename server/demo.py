"""``sidewalk demo``: the README's command 1 on the embedded default data.

Generates the synthetic campus (and the indoor lab, the out-of-distribution family) if absent,
ingests it, scores the planners and prints the summary.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer
from rich.markup import escape

# (family, robot, bags, seed, first bag id): 3 Jackal and 3 Spot campus bags, 2 lab bags.
DEMO_PLAN = (
    ("campus", "jackal", 3, 1, 1),
    ("campus", "spot", 3, 2, 21),
    ("lab", "jackal", 1, 3, 87),
    ("lab", "spot", 1, 4, 96),
)


DEMO_PLANNERS = "straight_line,move_base,move_base_social,human_aware,cohan"


def _evaluate(cli, dataset: str, specs: list, *, engine, home: Path, jobs: int) -> list:  # noqa: ANN001
    """Evaluate with progress bars; returns the outcomes."""
    from server.eval.evaluate import evaluate

    with cli._progress() as prog:
        tasks: dict[str, int] = {}

        def on_progress(name: str, done: int, total: int) -> None:
            if name not in tasks:
                tasks[name] = prog.add_task(f"evaluate {name} on {dataset}", total=max(total, 1))
            prog.update(tasks[name], completed=done if total else 1)

        return evaluate(dataset, specs, engine=engine, home=home, jobs=jobs, progress=on_progress)


def demo(
    seconds: Annotated[float, typer.Option(help="Duration of each generated bag (s).")] = 150.0,
    jobs: Annotated[int, typer.Option(min=1, help="Worker processes for evaluation.")] = 2,
    planners: Annotated[str, typer.Option(help="Geometric planners to score.")] = DEMO_PLANNERS,
    learning: Annotated[
        bool,
        typer.Option(help="Train bc, classifier and hybrid and add the paper's second figure."),
    ] = True,
) -> None:
    """Run the whole pipeline on the SYNTHETIC demo campus (generated into $SIDEWALK_HOME/demo).

    1. generates the bags if absent; 2. ingests them into 'demo-campus' and 'demo-lab';
    3. scores the planners (the paper's four geometric systems and the straight-line
    baseline) and writes the report (CDF figure, tables, CSV, Parquet) to
    $SIDEWALK_HOME/report/<dataset>/; 4. trains the classifier, BC and the hybrid on
    demo-campus (split by bag), scores bc and hybrid on both datasets and writes the paper's
    second figure to $SIDEWALK_HOME/report/learning/. Re-running reuses everything stored.
    """
    from server import cli
    from server.data.ingest import IngestOptions, find_bags, ingest_bag
    from server.eval.evaluate import PlannerSpec
    from server.eval.report import write_report
    from server.eval.results import load_scores, summary_table
    from server.settings import get_settings
    from server.sim.generate import generate

    home = get_settings().home
    demo_dir = get_settings().demo_dir
    engine = cli._db()
    with cli._progress() as prog:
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
                seconds=seconds,  # type: ignore[arg-type]
                seed=seed,
                first_id=first_id,
                progress=lambda f, task=task: prog.update(task, completed=int(f * 1000)),
            )
            prog.update(task, completed=1000)
            marker.touch()
    failed = False
    datasets = ("demo-campus", "demo-lab")
    for dataset in datasets:
        bags = find_bags([demo_dir / dataset.removeprefix("demo-")])
        with cli._progress() as prog:
            task = prog.add_task(f"ingest {dataset}", total=len(bags))
            for b in bags:
                o = ingest_bag(
                    b,
                    dataset,
                    engine=engine,
                    arrays_root=home / "arrays",
                    home=home,
                    opts=IngestOptions(),
                )
                if o.status == "failed":
                    failed = True
                    cli.err.print(
                        f"[red]failed[/] {escape(o.message)}", highlight=False, soft_wrap=True
                    )
                prog.advance(task)
        specs = [PlannerSpec(p.strip()) for p in planners.split(",") if p.strip()]
        outcomes = _evaluate(cli, dataset, specs, engine=engine, home=home, jobs=jobs)
        rows = load_scores(engine, dataset, [o.planner_config_id for o in outcomes])
        tables = [summary_table(rows, o.planner_config_id) for o in outcomes]
        cli.print_summary(tables, dataset, labels=False)
        cli.print_comparison(tables, dataset)
        files = write_report(rows, dataset, home / "report" / dataset)
        cli.out.print(
            f"report: {files.folder} (cdf.png, summary.md, scores.parquet, ...)", highlight=False
        )
    if learning:
        _learning_stage(cli, engine=engine, home=home, jobs=jobs)
    cli.out.print(
        f"Data: {demo_dir} (SYNTHETIC, generated by Sidewalk). Database: {get_settings().db_url}",
        highlight=False,
    )
    if failed:
        raise typer.Exit(1)


def _learning_stage(cli, *, engine, home: Path, jobs: int) -> None:  # noqa: ANN001
    """Train on demo-campus, score bc and hybrid on both datasets, write the second figure."""
    from server.eval.evaluate import PlannerSpec
    from server.eval.learning_report import write_learning_report
    from server.eval.results import load_scores, summary_table
    from server.learn.train import TrainConfig, train_model

    config = TrainConfig(ood_dataset="demo-lab")
    names: dict[str, str] = {}
    for kind in ("classifier", "bc", "hybrid"):
        with cli._progress() as prog:
            task = prog.add_task(f"train {kind} on demo-campus", total=1)

            def on_event(ev, task=task, prog=prog) -> None:  # noqa: ANN001
                if ev.stage == "batch":
                    prog.update(
                        task,
                        total=max(ev.n_batches * ev.n_epochs, 1),
                        completed=(ev.epoch - 1) * ev.n_batches + ev.batch,
                        description=f"train {ev.kind} epoch {ev.epoch}",
                    )

            ckpt = train_model(
                kind,
                engine=engine,
                home=home,
                dataset="demo-campus",  # type: ignore[arg-type]
                config=config,
                progress=on_event,
            )
            prog.update(task, completed=prog.tasks[0].total)
        names[kind] = ckpt.name
        cli.out.print(f"checkpoint {ckpt.name}", highlight=False)
    specs = [
        PlannerSpec("bc", (("checkpoint", names["bc"]),)),
        PlannerSpec("hybrid", (("checkpoint", names["hybrid"]),)),
    ]
    for dataset in ("demo-campus", "demo-lab"):
        outcomes = _evaluate(cli, dataset, specs, engine=engine, home=home, jobs=jobs)
        rows = load_scores(engine, dataset, [o.planner_config_id for o in outcomes])
        cli.print_comparison([summary_table(rows, o.planner_config_id) for o in outcomes], dataset)
    report = write_learning_report(engine, "demo-campus", "demo-lab", home / "report" / "learning")
    syn = " — SYNTHETIC data" if report.synthetic else ""
    from rich.table import Table

    table = Table(title=f"move_base vs bc vs hybrid{syn}")
    for c in ("split", "planner", "scenarios", "% ≤ 1 m", "% > 3 m"):
        table.add_column(c, justify="left" if c in ("split", "planner") else "right")
    for split_name, per in report.table.items():
        for planner, (n, comp, dev) in per.items():
            table.add_row(split_name, planner, str(n), f"{comp:.1f}", f"{dev:.1f}")
    cli.out.print(table)
    cli.out.print(
        f"learning report: {report.files[0].parent} (learning_cdf.png, ...)", highlight=False
    )
