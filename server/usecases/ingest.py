"""Ingest bag files and folders into a dataset (``sidewalk ingest``, the demo, import jobs).

One bad bag never stops the others: every input ends as an outcome (ingested, skipped or
failed with the reason), and nothing of a failed bag is kept.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from sqlalchemy.engine import Engine

from server.data.ingest import IngestOptions, IngestOutcome
from server.data.topic_map import Extrinsics, TopicMap
from server.usecases.errors import InvalidInput


@dataclass(frozen=True)
class IngestProgress:
    """Where an ingest stands: bag ``index`` of ``n_bags`` is ``fraction`` done; ``outcome``
    is set once that bag has finished."""

    bag: Path
    index: int
    n_bags: int
    fraction: float
    outcome: IngestOutcome | None = None


@dataclass
class IngestReport:
    """The outcome of each bag found, and the inputs that do not exist."""

    outcomes: list[IngestOutcome] = field(default_factory=list)
    missing: list[Path] = field(default_factory=list)
    stopped: bool = False  # should_stop() ended it before every bag was read

    @property
    def n_failed(self) -> int:
        return len(self.missing) + sum(o.status == "failed" for o in self.outcomes)

    @property
    def ok(self) -> bool:
        return self.n_failed == 0


def ingest_options(
    *,
    robot: str | None = None,
    topic_map_path: Path | None = None,
    lidar_extrinsics: Extrinsics | None = None,
    history_s: float = 2.0,
    goal_m: float = 10.0,
    stride_s: float = 0.5,
    tags_csv: Path | None = None,
    situations_csv: Path | None = None,
) -> tuple[IngestOptions, TopicMap]:
    """Checked ingest options and the topic map they name (``InvalidInput`` naming the
    option: a scenario parameter <= 0, an unreadable topic map, a robot it does not have)."""
    from server.data.scenarios import ScenarioParams
    from server.data.topic_map import TopicMapError, load_topic_map

    try:
        scenario = ScenarioParams(history_s=history_s, goal_distance_m=goal_m, stride_s=stride_s)
        tmap = load_topic_map(topic_map_path)
    except (ValueError, TopicMapError) as exc:
        raise InvalidInput(str(exc)) from exc
    if robot is not None and robot not in tmap.robots:
        raise InvalidInput(f"--robot must be one of {', '.join(tmap.robots)} (got '{robot}')")
    opts = IngestOptions(
        robot=robot,
        topic_map_path=topic_map_path,
        lidar_extrinsics=lidar_extrinsics,
        scenario=scenario,
        tags_csv=tags_csv,
        situations_csv=situations_csv,
    )
    return opts, tmap


def ingest_paths(
    engine: Engine,
    paths: Sequence[Path],
    dataset: str,
    *,
    options: IngestOptions | None = None,
    topic_map: TopicMap | None = None,
    progress: Callable[[IngestProgress], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
    home: Path | None = None,
) -> IngestReport:
    """Ingest the bags in ``paths`` (files, or folders searched recursively for ``*.bag``).

    Paths that do not exist are reported in ``missing``; ``InvalidInput`` when the paths
    exist but hold no bag at all, or the dataset name is empty. ``should_stop`` is asked
    before each bag. Arrays go under ``home`` (default SIDEWALK_HOME).
    """
    from server.data.ingest import find_bags, ingest_bag
    from server.settings import get_settings

    if not dataset.strip():
        raise InvalidInput("dataset name is empty")
    options = options or IngestOptions()
    if topic_map is None:
        topic_map = _topic_map(options)
    present = [Path(p) for p in paths if Path(p).exists()]
    report = IngestReport(missing=[Path(p) for p in paths if not Path(p).exists()])
    bags = find_bags(present)
    if not bags and not report.missing:
        shown = ", ".join(str(p) for p in paths) or "(no paths)"
        raise InvalidInput(f"no *.bag files found in {shown}")
    home = home or get_settings().home
    for k, bag in enumerate(bags):
        if should_stop is not None and should_stop():
            report.stopped = True
            break

        def on_fraction(_name: str, fraction: float, k: int = k, bag: Path = bag) -> None:
            if progress is not None:
                progress(IngestProgress(bag, k, len(bags), fraction))

        outcome = ingest_bag(
            bag,
            dataset,
            engine=engine,
            arrays_root=home / "arrays",
            home=home,
            opts=options,
            topic_map=topic_map,
            progress=on_fraction,
        )
        report.outcomes.append(outcome)
        if progress is not None:
            progress(IngestProgress(bag, k, len(bags), 1.0, outcome))
    return report


def _topic_map(options: IngestOptions) -> TopicMap:
    from server.data.topic_map import TopicMapError, load_topic_map

    try:
        return load_topic_map(options.topic_map_path)
    except (ValueError, TopicMapError) as exc:
        raise InvalidInput(str(exc)) from exc
