"""Deployment-time switching between the geometric and the learned planner (paper, §"Engineering
Endeavors During Deployment").

The hybrid planner's classifier votes per scenario, with no memory. On a robot that would make
the active planner flicker, so the paper adds two rules:

* **hysteresis voting**: the votes of the past ``n`` time steps are kept, and the active planner
  changes only when the share of votes for the *other* planner reaches ``r``;
* **safety override**: whenever the robot is within ``p`` metres of an obstacle it switches to
  the geometric planner at once and stays there for the next ``t`` seconds.

:class:`HysteresisSwitch` is that state machine, pure logic on ``(t_s, vote, distance)``;
:func:`min_obstacle_distance_m` measures the distance from one scenario's latest scan.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from server.data.scenarios import Scenario

__all__ = [
    "HysteresisSwitch",
    "SwitchDecision",
    "SwitchingConfig",
    "min_obstacle_distance_m",
]


@dataclass(frozen=True)
class SwitchingConfig:
    """Parameters n, r, p, t of the paper (set empirically per location and robot there).

    Votes missing while the window fills up count for neither planner, so at least
    ``ceil(r * n)`` votes for the other planner are needed before any switch.
    """

    window_n: int = 5  # past time steps (scenarios) voted over
    # Share of the window's votes the other planner needs before it takes over; applied in
    # both directions. Must exceed 0.5: at or below, both planners could reach it at once and
    # the active planner would flip every step.
    vote_threshold_r: float = 0.6
    safety_distance_m: float = 0.5  # m (p): at or within this, force the geometric planner
    safety_hold_s: float = 2.0  # s (t): ... and keep it for this long after the last trigger
    geometric: str = "move_base"  # vote / path name of the geometric planner (the fallback)
    learned: str = "bc"  # vote / path name of the learned planner

    def __post_init__(self) -> None:
        if isinstance(self.window_n, bool) or not isinstance(self.window_n, int):
            msg = f"window_n must be an integer number of steps (got {self.window_n!r})"
            raise ValueError(msg)
        if self.window_n < 1:
            msg = f"window_n must be >= 1 (got {self.window_n})"
            raise ValueError(msg)
        if not 0.5 < self.vote_threshold_r <= 1.0:
            msg = (
                f"vote_threshold_r must be in (0.5, 1] (got {self.vote_threshold_r}): at or "
                "below 0.5 both planners can reach it at once and the switch would flip-flop"
            )
            raise ValueError(msg)
        for name in ("safety_distance_m", "safety_hold_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                msg = f"{name} must be a finite number >= 0 (got {value})"
                raise ValueError(msg)
        for name in ("geometric", "learned"):
            if not isinstance(getattr(self, name), str) or not getattr(self, name):
                msg = f"{name} must be a non-empty planner name (got {getattr(self, name)!r})"
                raise ValueError(msg)
        if self.geometric == self.learned:
            msg = f"geometric and learned must differ (both are {self.geometric!r})"
            raise ValueError(msg)


@dataclass(frozen=True)
class SwitchDecision:
    """The switch's answer at one time step."""

    active: str  # planner whose path is executed now
    override: bool  # the safety override forced the geometric planner
    vote_share: float  # share of the window's n slots holding votes for the learned planner


class HysteresisSwitch:
    """Voting with hysteresis plus the time-based safety override; starts on the geometric
    planner. Feed it one call of :meth:`step` per time step, in time order."""

    def __init__(self, config: SwitchingConfig | None = None) -> None:
        self.config = config or SwitchingConfig()
        self.reset()

    def reset(self) -> None:
        """Forget all votes and any override; back to the geometric planner."""
        self._votes: deque[str] = deque(maxlen=self.config.window_n)
        self.active = self.config.geometric
        # The override lasts while t_s < _hold_until_s (the last trigger time + hold).
        self._hold_until_s = -math.inf
        self._last_t_s: float | None = None

    def step(self, t_s: float, vote: str, min_obstacle_distance_m: float) -> SwitchDecision:
        """Record ``vote`` at ``t_s`` (s, non-decreasing) and return the planner to execute.

        ``min_obstacle_distance_m`` is the current distance to the nearest obstacle (inf when
        unknown or none). Votes cast during an override still enter the window, so when the
        hold ends the switch resumes from the robot's recent votes, not from scratch.
        """
        cfg = self.config
        if vote not in (cfg.geometric, cfg.learned):
            msg = f"vote must be {cfg.geometric!r} or {cfg.learned!r} (got {vote!r})"
            raise ValueError(msg)
        if not math.isfinite(t_s):
            msg = f"t_s must be finite (got {t_s})"
            raise ValueError(msg)
        if self._last_t_s is not None and t_s < self._last_t_s:
            msg = f"time went backwards: t_s {t_s} after {self._last_t_s} (call reset() first)"
            raise ValueError(msg)
        if math.isnan(min_obstacle_distance_m):
            msg = "min_obstacle_distance_m is NaN (pass inf when no obstacle is seen)"
            raise ValueError(msg)
        self._last_t_s = t_s
        self._votes.append(vote)
        n_learned = sum(v == cfg.learned for v in self._votes)
        share_learned = n_learned / cfg.window_n
        share_geometric = (len(self._votes) - n_learned) / cfg.window_n
        if min_obstacle_distance_m <= cfg.safety_distance_m:
            # Re-triggering extends the hold: it counts from the latest close call.
            self._hold_until_s = max(self._hold_until_s, t_s + cfg.safety_hold_s)
            self.active = cfg.geometric
            return SwitchDecision(cfg.geometric, True, share_learned)
        if t_s < self._hold_until_s:
            return SwitchDecision(cfg.geometric, True, share_learned)
        if self.active == cfg.geometric and share_learned >= cfg.vote_threshold_r - 1e-12:
            self.active = cfg.learned
        elif self.active == cfg.learned and share_geometric >= cfg.vote_threshold_r - 1e-12:
            self.active = cfg.geometric
        return SwitchDecision(self.active, False, share_learned)


def min_obstacle_distance_m(
    scenario: Scenario,
    *,
    z_band: tuple[float, float] = (0.1, 2.0),
    footprint_radius_m: float | None = None,
) -> float:
    """Planar distance (m) from the robot at t, (0, 0), to the nearest LiDAR return of the
    scenario's latest scan with z (above base_link, i.e. ground) inside ``z_band`` (m).

    The band drops ground returns and overhangs the robot passes under. With
    ``footprint_radius_m`` (e.g. ``footprint_for(robot).inscribed_radius_m``) the result is the
    clearance beyond that radius, floored at 0. Returns inf without LiDAR or without any
    return in the band (nothing seen is no reason to override).
    """
    z_lo, z_hi = z_band
    if not z_lo < z_hi:
        msg = f"z_band must be (low, high) with low < high (got {z_band})"
        raise ValueError(msg)
    if not scenario.has_lidar or len(scenario.scans_robot) == 0:
        return math.inf
    # The newest scan is the robot's view at t; older ones show where obstacles were.
    latest = int(np.argmax(scenario.scan_dt_s)) if len(scenario.scan_dt_s) else -1
    pts = np.asarray(scenario.scans_robot[latest])
    z = pts[:, 2]
    in_band = (z >= z_lo) & (z <= z_hi)
    if not in_band.any():
        return math.inf
    d = float(np.sqrt(np.min(pts[in_band, 0].astype(np.float64) ** 2 + pts[in_band, 1] ** 2)))
    if footprint_radius_m is not None:
        d = max(d - footprint_radius_m, 0.0)
    return d
