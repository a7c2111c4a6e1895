"""Closed-loop playback of a bag through a switching planner (``sidewalk playback``)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from sqlalchemy.engine import Engine

from server.learn.switching import SwitchingConfig
from server.usecases.errors import InvalidInput, NotFound


def switching_config(
    *,
    window_n: int = 5,
    vote_threshold: float = 0.6,
    safety_distance_m: float = 0.5,
    safety_hold_s: float = 2.0,
) -> SwitchingConfig:
    """The hysteresis switch's n, r, p, t, checked (``InvalidInput`` naming the value)."""
    try:
        return SwitchingConfig(
            window_n=window_n,
            vote_threshold_r=vote_threshold,
            safety_distance_m=safety_distance_m,
            safety_hold_s=safety_hold_s,
        )
    except ValueError as exc:
        raise InvalidInput(str(exc)) from exc


def play_bag(
    engine: Engine,
    bag_id: int,
    *,
    planner: str = "hybrid",
    params: Mapping[str, Any] | None = None,
    switching: SwitchingConfig | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> dict[str, Any]:
    """Play bag ``bag_id``'s consecutive scenarios through ``planner`` with hysteresis voting
    and the safety override; stores which planner was active when and returns the run's
    summary with its ``run_id``."""
    from sqlmodel import Session

    from server.db.models import Bag
    from server.learn.playback import PlaybackError, playback, playback_summary
    from server.settings import get_settings
    from server.usecases.planning import build_planner

    with Session(engine) as session:
        if session.get(Bag, bag_id) is None:
            raise NotFound(
                f"no bag with id {bag_id}; `sidewalk scenarios --dataset NAME --json` shows "
                "each scenario's bag_id"
            )
    build_planner(planner, params, loc=("--set",))  # refuse a bad planner before any work
    try:
        run_id = playback(
            engine,
            get_settings().home,
            bag_id,
            planner=planner,
            overrides=dict(params or {}),
            switching=switching or SwitchingConfig(),
            progress=progress,
        )
        return {"run_id": run_id, **playback_summary(engine, run_id)}
    except (PlaybackError, ValueError) as exc:
        raise InvalidInput(str(exc)) from exc
