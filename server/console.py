"""Terminal output shared by the ``sidewalk`` commands (``server.cli``, ``server.demo``):
the two consoles, progress bars, JSON lines and the compliance tables.

Machine output goes to stdout; progress, warnings and errors to stderr.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rich.console import Console
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    Task,
    TaskID,
    TextColumn,
    TimeRemainingColumn,
)
from rich.table import Table
from sqlalchemy.engine import Engine

from server.eval.evaluate import PlannerSpec
from server.eval.results import SummaryTable
from server.usecases.evaluation import EvaluationRun

# Piped output (CI logs, files) gets wide tables instead of rich's 80-column default.
out = Console(width=None if sys.stdout.isatty() else 160)  # stdout: tables and JSON
err = Console(stderr=True, width=None if sys.stderr.isatty() else 160)  # progress, warnings


def one_line(text: str) -> str:
    """``text`` on one line (an error message quoting a multi-line reason stays one line)."""
    return " ".join(str(text).split())


def error(message: str) -> None:
    """``error: MESSAGE`` on stderr, on one line however wide the terminal."""
    err.print("[bold red]error:[/] ", end="")
    err.print(one_line(message), markup=False, highlight=False, soft_wrap=True)


class LazyProgress:
    """Progress bars on stderr that appear with the first task: a request refused before
    any work starts shows its one error line and nothing else."""

    def __init__(self) -> None:
        self._bars: Progress | None = None

    def __enter__(self) -> LazyProgress:
        return self

    def __exit__(self, *_exc: object) -> None:
        if self._bars is not None:
            self._bars.stop()

    def add_task(self, description: str, total: float | None = None, **fields: Any) -> TaskID:
        if self._bars is None:
            self._bars = Progress(
                TextColumn("[progress.description]{task.description}"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeRemainingColumn(),
                console=err,
                transient=False,
            )
            self._bars.start()
        return self._bars.add_task(description, total=total, **fields)

    def update(self, task: TaskID, **fields: Any) -> None:
        assert self._bars is not None, "update before add_task"
        self._bars.update(task, **fields)

    @property
    def tasks(self) -> list[Task]:
        return [] if self._bars is None else self._bars.tasks


def progress() -> LazyProgress:
    """Progress bars for a ``with`` block (see :class:`LazyProgress`)."""
    return LazyProgress()


def print_json(data: Any) -> None:
    """One compact JSON document on stdout."""
    sys.stdout.write(json.dumps(data, indent=None, separators=(",", ":"), default=str) + "\n")


def _pct(v: float) -> str:
    return "–" if v != v else f"{v:.1f}"


def print_summary(tables: Sequence[SummaryTable], dataset: str, *, labels: bool = True) -> None:
    """Scenarios per bag, % compliant (Hausdorff <= ε) and % significant deviations, per
    planner; then per label (unless ``labels`` is False)."""
    for t in tables:
        syn = " — SYNTHETIC data" if t.synthetic else ""
        le, gt = f"% ≤ {t.total.eps:g} m", f"% > {t.total.deviation:g} m"
        table = Table(title=f"{t.planner} on '{dataset}'{syn}")
        for c in ("bag", "scenarios", le, gt, "median [m]"):
            table.add_column(c, justify="right" if c != "bag" else "left", overflow="fold")
        for b, s in t.per_bag.items():
            table.add_row(b, str(s.n), _pct(s.pct_compliant), _pct(s.pct_deviation), _pct(s.median))
        s = t.total
        table.add_row(
            "[bold]all[/]",
            f"[bold]{s.n}[/]",
            f"[bold]{_pct(s.pct_compliant)}[/]",
            f"[bold]{_pct(s.pct_deviation)}[/]",
            f"[bold]{_pct(s.median)}[/]",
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
            head = what.split(" (")[0]
            lt = Table(title=f"{t.planner} per {what}{syn}")
            for c in (head, "scenarios", le, gt, "median [m]"):
                lt.add_column(c, justify="left" if c == head else "right", overflow="fold")
            for lab, s in groups.items():
                lt.add_row(
                    lab, str(s.n), _pct(s.pct_compliant), _pct(s.pct_deviation), _pct(s.median)
                )
            out.print(lt)


def print_comparison(tables: Sequence[SummaryTable], dataset: str) -> None:
    """One row per planner: the paper's numbers side by side."""
    if not tables:
        return
    syn = " — SYNTHETIC data" if any(t.synthetic for t in tables) else ""
    first = tables[0].total
    table = Table(title=f"planners on '{dataset}'{syn}")
    for c in (
        "planner",
        "scenarios",
        f"% ≤ {first.eps:g} m",
        f"% > {first.deviation:g} m",
        "median [m]",
        "p90 [m]",
    ):
        table.add_column(c, justify="left" if c == "planner" else "right")
    for t in tables:
        s = t.total
        cells = [f"{v:.1f}" if v == v else "–" for v in (s.pct_compliant, s.pct_deviation)]
        cells += [f"{v:.2f}" if v == v else "–" for v in (s.median, s.p90)]
        table.add_row(t.planner, str(s.n), *cells)
    out.print(table)


def evaluate_with_progress(
    engine: Engine,
    dataset: str,
    specs: Sequence[PlannerSpec],
    *,
    jobs: int,
    scheduler: str | None = None,
    home: Path | None = None,
) -> EvaluationRun:
    """:func:`server.usecases.evaluation.evaluate_dataset` with one progress bar per planner."""
    from server.usecases.evaluation import evaluate_dataset

    with progress() as prog:
        tasks: dict[str, Any] = {}

        def on_progress(name: str, done: int, total: int) -> None:
            if name not in tasks:
                tasks[name] = prog.add_task(f"evaluate {name} on {dataset}", total=max(total, 1))
            prog.update(tasks[name], completed=done if total else 1)

        return evaluate_dataset(
            engine,
            dataset,
            specs,
            jobs=jobs,
            scheduler=scheduler,
            progress=on_progress,
            home=home,
        )
