"""Playback: run a switching planner along one bag's consecutive scenarios, as on the robot.

The paper's playback tests replay recorded data and let the hybrid planner pick, at every
scenario, between ``move_base`` and BC. Here the planner (``hybrid`` by default) is asked for
its raw per-scenario vote and both candidate paths; :class:`HysteresisSwitch` turns the votes
into the planner actually executed (hysteresis plus the safety override), and the executed
path is scored against the human demonstration with the paper's Hausdorff distance.

One ``PlaybackRun`` row plus one ``PlaybackStep`` per scenario are written in a single
transaction at the end of the run, so a failure anywhere leaves nothing behind.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy.engine import Engine
from sqlmodel import Session, col, select

from server.data.bag_arrays import BagArrays
from server.data.scenarios import build_scenario
from server.db.models import Bag, PlaybackRun, PlaybackStep, Scenario
from server.eval.compliance import DEFAULT_EPS_M
from server.eval.hausdorff import hausdorff
from server.learn.switching import HysteresisSwitch, SwitchingConfig, min_obstacle_distance_m
from server.planners.base import PlanResult, config_dict, config_hash
from server.planners.costmap import footprint_for
from server.planners.registry import make_planner

__all__ = ["PlaybackError", "playback", "playback_summary"]

Z_BAND_M = (0.1, 2.0)  # m above ground: LiDAR returns that count as obstacles for the override

ProgressFn = Callable[[int, int], None]  # (scenarios done, scenarios in the bag)


class PlaybackError(ValueError):
    """Bad playback request (unknown bag or run, no scenarios, planner without votes)."""


def _read_layers(
    result: PlanResult, planner: str, switching: SwitchingConfig
) -> tuple[str, dict[str, np.ndarray], float | None]:
    """(raw vote, candidate paths by planner name, p_compliant) from a plan's hybrid layer."""
    gate = result.layers.hybrid
    if gate is None:
        has = ", ".join(map(repr, result.layers.names())) or "none"
        msg = (
            f"planner '{planner}' cannot be played back: its plan has no 'hybrid' layer "
            f"(has: {has}); playback needs the raw per-scenario vote and both candidate "
            "paths, as the hybrid planner returns them"
        )
        raise PlaybackError(msg)
    lacking = [p for p in (switching.geometric, switching.learned) if p not in gate.paths]
    if lacking:
        msg = (
            f"planner '{planner}': layers.hybrid.paths lacks {', '.join(map(repr, lacking))} "
            f"(has: {', '.join(map(repr, gate.paths)) or 'none'})"
        )
        raise PlaybackError(msg)
    if gate.vote not in (switching.geometric, switching.learned):
        msg = (
            f"planner '{planner}': layers.hybrid.vote is {gate.vote!r}, expected "
            f"{switching.geometric!r} or {switching.learned!r}"
        )
        raise PlaybackError(msg)
    p = gate.p_compliant
    out = {
        name: np.asarray(path, dtype=np.float64).reshape(-1, 2) for name, path in gate.paths.items()
    }
    return gate.vote, out, None if p is None else float(p)


def _executed_hausdorff(path_robot: np.ndarray, demo_robot: np.ndarray) -> float:
    # A failed candidate (no points) scores inf, the rule of server.eval.evaluate.score_plan.
    if path_robot.shape[0] == 0:
        return math.inf
    return hausdorff(path_robot, demo_robot)


def playback(
    engine: Engine,
    home: Path,
    bag_id: int,
    *,
    planner: str = "hybrid",
    overrides: dict[str, Any] | None = None,
    switching: SwitchingConfig = SwitchingConfig(),  # frozen, so a shared default is safe
    progress: ProgressFn | None = None,
    from_footprint: bool = True,
) -> int:
    """Play bag ``bag_id``'s scenarios (in ``k`` order) through ``planner`` and the switch.

    Args:
        engine: database with the ingested bag.
        home: SIDEWALK_HOME (the bag's arrays live under it).
        bag_id: the bag to play back.
        planner: a registered planner whose ``plan`` returns ``layers.hybrid`` (a
            ``HybridVote``) with ``paths`` for both ``switching.geometric`` and
            ``switching.learned`` (``p_compliant`` is stored when present).
        overrides: planner parameters (dotted keys), as for ``make_planner``.
        switching: n, r, p, t of the deployment switch.
        progress: called as ``progress(done, total)`` after every scenario (and once at 0).
        from_footprint: measure the safety distance p from the robot's inscribed footprint
            radius (clearance) rather than from base_link.

    Returns:
        The id of the stored ``PlaybackRun``.

    Raises:
        PlaybackError: unknown bag, bag without scenarios, or a planner without votes/paths.
    """
    with Session(engine) as session:
        bag = session.get(Bag, bag_id)
        if bag is None:
            msg = f"no bag with id {bag_id}"
            raise PlaybackError(msg)
        rows = session.exec(
            select(Scenario.id, Scenario.odom_index, Scenario.goal_index)
            .where(Scenario.bag_id == bag_id)
            .order_by(col(Scenario.k))
        ).all()
        arrays_dir, history_s, robot = bag.arrays_dir, bag.history_s, bag.robot
    if not rows:
        msg = f"bag {bag_id} has no scenarios to play back"
        raise PlaybackError(msg)
    plan = make_planner(planner, overrides)
    radius_m = footprint_for(robot).inscribed_radius_m if from_footprint else None
    arrays = BagArrays(home / arrays_dir)
    switch = HysteresisSwitch(switching)
    total = len(rows)
    if progress is not None:
        progress(0, total)
    steps: list[dict[str, Any]] = []  # PlaybackStep fields but run_id, known once the run is stored
    for done, (sid, odom_index, goal_index) in enumerate(rows, start=1):
        sc = build_scenario(
            arrays, odom_index, goal_index, history_s=history_s, scenario_id=sid, bag_id=bag_id
        )
        vote, paths, p_compliant = _read_layers(plan.plan(sc), planner, switching)
        distance_m = min_obstacle_distance_m(sc, z_band=Z_BAND_M, footprint_radius_m=radius_m)
        decision = switch.step(sc.t_s, vote, distance_m)
        steps.append(
            {
                "scenario_id": sid,
                "t_s": sc.t_s,
                "active": decision.active,
                "p_compliant": p_compliant,
                "vote": vote,
                "override": decision.override,
                "hausdorff": _executed_hausdorff(paths[decision.active], sc.demo_robot),
            }
        )
        if progress is not None:
            progress(done, total)
    config = {
        "switching": dataclasses.asdict(switching),
        "planner_config": config_dict(plan.config),
        "planner_config_hash": config_hash(planner, plan.config),
        "overrides": dict(overrides or {}),
        "obstacle_distance": {
            "z_band_m": list(Z_BAND_M),
            "from_footprint": from_footprint,
            "footprint_radius_m": radius_m,
        },
    }
    with Session(engine) as session:
        run = PlaybackRun(bag_id=bag_id, planner=planner, config=config)
        session.add(run)
        session.flush()  # the run's id, inside the same transaction as its steps
        assert run.id is not None
        run_id = run.id
        session.add_all([PlaybackStep(run_id=run_id, **step) for step in steps])
        session.commit()
    return run_id


def playback_summary(engine: Engine, run_id: int) -> dict[str, Any]:
    """What a playback did: time on each planner, switches, overrides, Hausdorff per planner.

    Time shares weight each step by the time until the next one (the executed planner holds
    until then); the last step counts for the median stride. Hausdorff means include inf for
    failed plans, and ``pct_compliant`` uses the paper's eps = 1.0 m.
    """
    with Session(engine) as session:
        run = session.get(PlaybackRun, run_id)
        if run is None:
            msg = f"no playback run with id {run_id}"
            raise PlaybackError(msg)
        steps = session.exec(
            select(PlaybackStep)
            .join(Scenario, col(Scenario.id) == PlaybackStep.scenario_id)
            .where(PlaybackStep.run_id == run_id)
            .order_by(col(Scenario.k))
        ).all()
        bag_id, planner, config = run.bag_id, run.planner, dict(run.config)
    geometric = config.get("switching", {}).get("geometric", SwitchingConfig().geometric)
    active = [s.active for s in steps]
    t_s = np.array([s.t_s for s in steps], dtype=np.float64)
    h = np.array([math.inf if s.hausdorff is None else s.hausdorff for s in steps])
    override = np.array([s.override for s in steps], dtype=bool)
    if len(steps) > 1:
        dt_s = np.diff(t_s)
        weights = np.append(dt_s, np.median(dt_s))
    else:
        weights = np.ones(len(steps))
    if weights.sum() <= 0:  # all steps at one instant: fall back to counting steps
        weights = np.ones(len(steps))
    names = sorted(set(active))
    # The switch starts on the geometric planner, so starting on another is a switch too.
    n_switches = sum(a != b for a, b in zip([geometric, *active[:-1]], active, strict=True))
    # An override episode is a maximal run of consecutive override steps.
    n_episodes = int(np.sum(override[1:] & ~override[:-1]) + (override[:1].sum()))
    per_planner = {}
    for name in names:
        sel = np.array([a == name for a in active])
        per_planner[name] = {
            "n_steps": int(sel.sum()),
            "time_share": float(weights[sel].sum() / weights.sum()),
            "mean_hausdorff": float(h[sel].mean()),
            "pct_compliant": float(100.0 * np.mean(h[sel] <= DEFAULT_EPS_M)),
        }
    return {
        "run_id": run_id,
        "bag_id": bag_id,
        "planner": planner,
        "n_steps": len(steps),
        "duration_s": float(t_s[-1] - t_s[0]) if len(steps) else 0.0,
        "time_share": {n: per_planner[n]["time_share"] for n in names},
        "mean_hausdorff": {n: per_planner[n]["mean_hausdorff"] for n in names},
        "per_planner": per_planner,
        "n_switches": n_switches,
        "n_override_steps": int(override.sum()),
        "n_override_episodes": n_episodes,
        "n_vote_disagreements": sum(s.vote != s.active for s in steps),
        "overall_mean_hausdorff": float(h.mean()) if len(steps) else math.nan,
        "overall_pct_compliant": (
            float(100.0 * np.mean(h <= DEFAULT_EPS_M)) if len(steps) else math.nan
        ),
        "switching": config.get("switching", {}),
    }
