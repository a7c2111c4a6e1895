"""Deployment switch: hysteresis voting over n steps, safety override for t seconds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from server.data.scenarios import Scenario
from server.learn.switching import (
    HysteresisSwitch,
    SwitchDecision,
    SwitchingConfig,
    min_obstacle_distance_m,
)
from server.planners.costmap import footprint_for
from tests.utils.scenarios import make_scenario

FAR = math.inf  # no obstacle anywhere near


def run(votes: str, *, config: SwitchingConfig | None = None, stride_s: float = 0.5) -> str:
    """Active planner per step ('m' / 'b') for votes given as a string of 'm' / 'b'."""
    sw = HysteresisSwitch(config)
    name = {"m": "move_base", "b": "bc"}
    out = [sw.step(i * stride_s, name[v], FAR).active for i, v in enumerate(votes)]
    return "".join("b" if a == "bc" else "m" for a in out)


def test_defaults() -> None:
    c = SwitchingConfig()
    assert (c.window_n, c.vote_threshold_r, c.safety_distance_m, c.safety_hold_s) == (
        5,
        0.6,
        0.5,
        2.0,
    )
    assert (c.geometric, c.learned) == ("move_base", "bc")


def test_switches_exactly_when_share_reaches_r() -> None:
    # n=5, r=0.6: the other planner needs 3 of the last 5 votes.
    votes = "mmbbbbmmmmm"
    # step 4: window m,m,b,b,b -> bc 3/5: switch; step 8: b,b,m,m,m -> move_base 3/5: back.
    assert run(votes) == "mmmmbbbbmmm"


def test_vote_share_is_the_learned_share_of_n_slots() -> None:
    sw = HysteresisSwitch()
    shares = [sw.step(i * 0.5, v, FAR).vote_share for i, v in enumerate(["bc", "bc", "move_base"])]
    # Missing votes while the window fills count for neither planner.
    assert shares == pytest.approx([0.2, 0.4, 0.4])


def test_single_stray_vote_never_switches() -> None:
    assert run("mmmmmbmmmmmbmmmm") == "m" * 16
    assert run("bbbbbbbmbbbbbbmbbb") == "mm" + "b" * 16  # switched at step 2, then stays


def test_two_of_five_is_not_enough_but_three_is() -> None:
    assert run("bmbmmbmmbm") == "m" * 10  # never 3 bc in any window of 5
    assert run("bmbmb") == "mmmmb"  # 3 of 5, though not consecutive


def test_no_early_switch_while_the_window_fills() -> None:
    # The very first votes are unanimous but only 1/5, 2/5 of the window.
    assert run("bbb") == "mmb"


def test_threshold_one_needs_a_unanimous_window() -> None:
    cfg = SwitchingConfig(window_n=3, vote_threshold_r=1.0)
    assert run("bbmbbbmbb", config=cfg) == "mmmmmbbbb"


def test_stays_on_bc_inside_the_dead_band() -> None:
    # On bc, move_base must reach 3/5 too: 2 of 5 keeps bc.
    assert run("bbbbbmbmbbmb") == "mmbbbbbbbbbb"


def test_safety_override_holds_geometric_for_t_seconds_then_resumes() -> None:
    sw = HysteresisSwitch()
    t = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5]
    for ti in t[:5]:
        d = sw.step(ti, "bc", FAR)
    assert d == SwitchDecision("bc", False, 1.0)
    # An obstacle at 0.3 m (< p = 0.5 m) at t = 2.5 s: move_base at once, until t >= 4.5 s.
    d = sw.step(2.5, "bc", 0.3)
    assert d == SwitchDecision("move_base", True, 1.0)
    for ti in (3.0, 3.5, 4.0):
        d = sw.step(ti, "bc", FAR)  # clear again, all votes for bc, but still held
        assert (d.active, d.override) == ("move_base", True)
    # Hold over: the window (all bc) switches straight back.
    assert sw.step(4.5, "bc", FAR) == SwitchDecision("bc", False, 1.0)


def test_override_at_exactly_p_and_retrigger_extends_hold() -> None:
    sw = HysteresisSwitch()
    assert sw.step(0.0, "move_base", 0.5).override  # "within p" includes p itself
    assert sw.step(1.5, "move_base", 0.49).override  # re-trigger: hold now until 3.5 s
    assert sw.step(3.0, "move_base", FAR).override
    assert sw.step(3.49, "move_base", FAR).override
    assert not sw.step(3.5, "move_base", FAR).override
    assert not sw.step(3.6, "move_base", 0.51).override


def test_override_uses_time_not_step_count() -> None:
    # Irregular strides: 0.1 s steps, then a 1.95 s gap, then one long jump past the hold.
    sw = HysteresisSwitch()
    for i in range(5):
        sw.step(i * 0.1, "bc", FAR)
    assert sw.step(0.5, "bc", FAR).active == "bc"
    assert sw.step(0.6, "bc", 0.2).override  # hold until 2.6 s
    assert sw.step(2.55, "bc", FAR) == SwitchDecision("move_base", True, 1.0)
    assert sw.step(10.0, "bc", FAR) == SwitchDecision("bc", False, 1.0)


def test_votes_during_override_enter_the_window() -> None:
    sw = HysteresisSwitch()
    for i, v in enumerate(["move_base"] * 3):
        sw.step(i * 0.5, v, FAR)
    sw.step(1.5, "bc", 0.1)  # override, hold until 3.5 s
    sw.step(2.0, "bc", FAR)
    sw.step(2.5, "bc", FAR)  # window m,m,b,b,b: bc would switch now, but held
    d = sw.step(3.5, "move_base", FAR)  # window m,b,b,b,m: bc 3/5 -> switch on release
    assert d == SwitchDecision("bc", False, 0.6)


def test_zero_hold_overrides_only_while_close() -> None:
    sw = HysteresisSwitch(SwitchingConfig(safety_hold_s=0.0))
    assert sw.step(0.0, "move_base", 0.1).override
    assert not sw.step(0.0, "move_base", FAR).override


def test_reset_and_time_order() -> None:
    sw = HysteresisSwitch()
    for i in range(5):
        sw.step(float(i), "bc", FAR)
    assert sw.active == "bc"
    with pytest.raises(ValueError, match="time went backwards"):
        sw.step(1.0, "bc", FAR)
    sw.step(4.0, "bc", FAR)  # equal time stamps are fine
    sw.reset()
    assert sw.active == "move_base"
    assert sw.step(0.0, "bc", FAR) == SwitchDecision("move_base", False, 0.2)


def test_bad_inputs() -> None:
    sw = HysteresisSwitch()
    with pytest.raises(ValueError, match="vote must be 'move_base' or 'bc'"):
        sw.step(0.0, "hateb", FAR)
    with pytest.raises(ValueError, match="NaN"):
        sw.step(0.0, "bc", math.nan)
    with pytest.raises(ValueError, match="t_s must be finite"):
        sw.step(math.nan, "bc", FAR)


def test_custom_planner_names() -> None:
    cfg = SwitchingConfig(window_n=1, vote_threshold_r=1.0, geometric="dwa", learned="il")
    sw = HysteresisSwitch(cfg)
    assert sw.step(0.0, "il", FAR).active == "il"
    assert sw.step(0.1, "il", 0.2) == SwitchDecision("dwa", True, 1.0)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"window_n": 0}, "window_n must be >= 1"),
        ({"window_n": 2.5}, "window_n must be an integer"),
        ({"vote_threshold_r": 0.5}, r"vote_threshold_r must be in \(0.5, 1\]"),
        ({"vote_threshold_r": 1.2}, r"vote_threshold_r must be in \(0.5, 1\]"),
        ({"safety_distance_m": -0.1}, "safety_distance_m must be a finite number >= 0"),
        ({"safety_hold_s": math.inf}, "safety_hold_s must be a finite number >= 0"),
        ({"learned": ""}, "learned must be a non-empty planner name"),
        ({"learned": "move_base"}, "geometric and learned must differ"),
    ],
)
def test_config_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        SwitchingConfig(**kwargs)


# --- min_obstacle_distance_m -----------------------------------------------------------------


def test_distance_to_nearest_return_in_band() -> None:
    # A box whose near face is at x = 1.2 m, centred ahead: nearest in-band return ~1.2 m.
    sc = make_scenario((10.0, 0.0), boxes=[(1.5, 0.0, 0.6, 0.6)], h_res_deg=0.5, n_scans=4)
    d = min_obstacle_distance_m(sc)
    assert d == pytest.approx(1.2, abs=0.01)
    jackal = footprint_for("jackal").inscribed_radius_m
    assert min_obstacle_distance_m(sc, footprint_radius_m=jackal) == pytest.approx(d - jackal)
    # Far more clearance than the robot has: floored at 0, never negative.
    assert min_obstacle_distance_m(sc, footprint_radius_m=5.0) == 0.0


def test_ground_and_high_returns_are_ignored() -> None:
    # Nothing but ground within range: all returns have z ~ 0, outside the band.
    sc = make_scenario((10.0, 0.0), n_scans=2)
    assert sum(len(s) for s in sc.scans_robot) > 0
    assert min_obstacle_distance_m(sc) == math.inf
    # The same box seen only with a band above its 1 m height: nothing.
    box = make_scenario((10.0, 0.0), boxes=[(1.5, 0.0, 0.6, 0.6)], n_scans=2)
    assert min_obstacle_distance_m(box, z_band=(1.1, 2.0)) == math.inf


def test_only_the_latest_scan_counts() -> None:
    # A person walking away along +x at 1 m/s: 1.0 m off at t - 1 s, 2.0 m off at t.
    sc = make_scenario((10.0, 0.0), people=[(2.25, 0.0, 1.0, 0.0)], n_scans=4, h_res_deg=0.5)
    assert min_obstacle_distance_m(sc) == pytest.approx(2.0, abs=0.01)
    # Reorder the scans: the latest one is found by its time, not its position.
    rev = Scenario(
        **{
            **sc.__dict__,
            "scans_robot": sc.scans_robot[::-1],
            "scan_dt_s": sc.scan_dt_s[::-1].copy(),
        }
    )
    assert min_obstacle_distance_m(rev) == pytest.approx(2.0, abs=0.01)


def test_hand_made_points_and_no_lidar() -> None:
    sc = make_scenario((10.0, 0.0), n_scans=1)
    pts = np.array(
        [
            [0.3, 0.4, 0.05, 1.0],  # 0.5 m but below the band (ground)
            [3.0, 4.0, 0.5, 1.0],  # 5.0 m
            [-1.2, 1.6, 1.0, 1.0],  # 2.0 m, behind the robot: counts too
            [0.6, 0.8, 2.5, 1.0],  # 1.0 m but above the band (overhang)
        ],
        dtype=np.float32,
    )
    hand = Scenario(**{**sc.__dict__, "scans_robot": (pts,), "scan_dt_s": np.array([0.0])})
    assert min_obstacle_distance_m(hand) == pytest.approx(2.0)
    assert min_obstacle_distance_m(hand, z_band=(0.0, 3.0)) == pytest.approx(0.5)
    blind = Scenario(**{**sc.__dict__, "scans_robot": (), "scan_dt_s": np.zeros(0)})
    assert min_obstacle_distance_m(blind) == math.inf
    no_lidar = Scenario(**{**hand.__dict__, "has_lidar": False})
    assert min_obstacle_distance_m(no_lidar) == math.inf
    with pytest.raises(ValueError, match="z_band"):
        min_obstacle_distance_m(hand, z_band=(2.0, 0.1))
