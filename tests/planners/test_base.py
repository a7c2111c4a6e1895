"""The typed planner result: statuses, validation, and selecting layers by name."""

from __future__ import annotations

import numpy as np
import pytest

from server.perception.people import Person
from server.planners.base import (
    LAYER_NAMES,
    PLAN_STATUSES,
    HybridVote,
    PlanLayers,
    PlanResult,
)

PATH = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.5]])


def test_statuses_are_exactly_three() -> None:
    assert PLAN_STATUSES == ("ok", "partial", "failed")


def test_ok_partial_and_failed_results() -> None:
    ok = PlanResult(PATH, 0.01)
    assert ok.status == "ok" and ok.reason == "" and not ok.failed
    assert ok.path_robot.dtype == np.float64 and ok.layers == PlanLayers()
    partial = PlanResult(PATH, 0.01, status="partial", reason="budget ran out")
    assert not partial.failed
    failed = PlanResult.failure("no route", 0.02)
    assert failed.failed and failed.status == "failed" and failed.reason == "no route"
    assert failed.path_robot.shape == (0, 2)


def test_a_path_given_as_a_list_is_stored_as_an_n_by_2_array() -> None:
    r = PlanResult([[0, 0], [1, 1]], 0.0)  # type: ignore[arg-type]
    assert isinstance(r.path_robot, np.ndarray) and r.path_robot.shape == (2, 2)
    empty = PlanResult(np.zeros(0), 0.0, status="failed", reason="x")
    assert empty.path_robot.shape == (0, 2)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"status": "done"}, "status must be one of"),
        ({"path_robot": np.zeros((3, 3))}, r"must be \(N, 2\), got shape \(3, 3\)"),
        ({"path_robot": np.array([[0.0, 0.0], [np.nan, 1.0]])}, "non-finite"),
        ({"path_robot": np.zeros((0, 2))}, "status 'ok' with 0 path points"),
        ({"status": "failed", "reason": "no route"}, "status 'failed' with 3 path points"),
        ({"status": "partial"}, "reason must be empty when ok and say why otherwise"),
        ({"status": "partial", "reason": "  "}, "reason must be empty when ok"),
        ({"reason": "why?"}, "reason must be empty when ok"),
        ({"duration_s": -1.0}, "duration_s must be finite and >= 0"),
        ({"duration_s": float("nan")}, "duration_s must be finite and >= 0"),
    ],
)
def test_invalid_results_are_refused(kwargs: dict, match: str) -> None:
    args = {"path_robot": PATH, "duration_s": 0.0} | kwargs
    path, duration = args.pop("path_robot"), args.pop("duration_s")
    with pytest.raises(ValueError, match=match):
        PlanResult(path, duration, **args)


def test_layers_must_be_typed() -> None:
    with pytest.raises(TypeError, match="layers must be PlanLayers, got dict"):
        PlanResult(PATH, 0.0, layers={"costmap": None})  # type: ignore[arg-type]


def test_layers_by_name() -> None:
    people = (Person(1.0, 2.0, 0.5, 0.0, 0.25),)
    gate = HybridVote(vote="bc", paths={"bc": PATH, "move_base": np.zeros((0, 2))})
    layers = PlanLayers(people=people, proxemic=np.zeros((2, 2), np.uint8), hybrid=gate)
    assert layers.names() == ("people", "proxemic", "hybrid")
    kept = layers.only(["people", "costmap"])
    assert kept.names() == ("people",) and kept.people == people
    assert layers.only([]).names() == ()
    with pytest.raises(ValueError, match="unknown plan layer\\(s\\) lidar, x \\(layers: costmap"):
        layers.only(["x", "people", "lidar"])
    with pytest.raises(TypeError, match="not the string 'people'"):
        layers.only("people")
    result = PlanResult(PATH, 0.0, layers=layers).with_layers(["hybrid"])
    assert result.layers.names() == ("hybrid",) and result.layers.hybrid is gate
    assert set(LAYER_NAMES) >= {"costmap", "potential", "people", "hybrid", "checkpoint"}
