"""Planners: list them, turn a request into planner specs, build one, plan and score one
scenario now, draw the bird's-eye view.

A planner request is one type everywhere, ``server.eval.evaluate.PlannerSpec`` (name,
parameter overrides, optional YAML/JSON file): from ``--planners a,b --set k=v --config F``,
from an API body, from a stored job.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy.engine import Engine

from server.eval.evaluate import PlannerSpec
from server.usecases.errors import InvalidInput, NotFound
from server.usecases.jsonable import finite


def _names() -> list[str]:
    from server.planners.registry import planner_names

    return planner_names()


def _planner_class(name: str) -> type:
    """The class of an installed planner (``NotFound`` listing the others); imports only its
    own module, so checking ``straight_line`` never imports torch."""
    from server.planners.registry import PlannerError, planner_class

    names = _names()
    if name not in names:
        raise NotFound(_unknown(name, names))
    try:
        return planner_class(name)
    except PlannerError as exc:  # a broken plugin: nothing the request can change
        raise InvalidInput(f"{exc}; reinstall or remove that package") from exc


def _jsonable(value: Any) -> Any:
    return json.loads(json.dumps(value, default=str))


def _describe(name: str, cls: type) -> dict[str, Any]:
    from server.planners.registry import parameter_table

    return {
        "name": name,
        "class": f"{cls.__module__}.{cls.__qualname__}",
        "doc": (cls.__doc__ or "").strip(),
        "parameters": [{**p, "default": _jsonable(p["default"])} for p in parameter_table(cls)],
    }


def list_planners() -> list[dict[str, Any]]:
    """Every installed planner: name, class, doc and its parameters with types and defaults
    (imports them all, torch included)."""
    return [_describe(name, _planner_class(name)) for name in _names()]


def get_planner(name: str) -> dict[str, Any]:
    """One planner as :func:`list_planners` describes it; ``NotFound`` lists the others."""
    return _describe(name, _planner_class(name))


def _unknown(name: str, names: Sequence[str]) -> str:
    return (
        f"unknown planner '{name}' (available: {', '.join(names) or 'none'}); "
        "`sidewalk planners` lists them"
    )


def planner_specs(
    planners: str | Sequence[str],
    set_pairs: Sequence[str] = (),
    config_file: Path | None = None,
) -> list[PlannerSpec]:
    """PlannerSpecs from ``--planners a,b``, ``--set [planner.]key=value`` and ``--config``.

    An unprefixed key goes to every listed planner that has such a parameter; a key no listed
    planner has is refused, naming it.
    """
    from server.planners.registry import PlannerError, parameter_names, parse_set

    names = (
        [p.strip() for p in planners.split(",") if p.strip()]
        if isinstance(planners, str)
        else [p.strip() for p in planners if p.strip()]
    )
    if not names:
        raise InvalidInput("--planners is empty: name at least one (`sidewalk planners`)")
    installed = _names()
    unknown = [n for n in names if n not in installed]
    if unknown:
        raise NotFound(
            f"unknown planner(s) {', '.join(unknown)} (available: {', '.join(installed)}); "
            "`sidewalk planners` lists them"
        )
    try:
        pairs = parse_set(list(set_pairs))
    except PlannerError as exc:
        raise InvalidInput(str(exc)) from exc
    params = {n: parameter_names(_planner_class(n)) for n in names}
    per_planner: dict[str, dict[str, str]] = {n: {} for n in names}
    for key, value in pairs.items():
        head, _, rest = key.partition(".")
        if head in names and rest:  # planner.key=value
            per_planner[head][rest] = value
            continue
        takers = [n for n in names if key in params[n]]
        if not takers:
            raise InvalidInput(
                f"--set {key}: none of {', '.join(names)} has a parameter '{key}' "
                "(`sidewalk planners` lists them)"
            )
        for n in takers:
            per_planner[n][key] = value
    return [PlannerSpec(n, tuple(sorted(per_planner[n].items())), config_file) for n in names]


def _check_types(cls: type, name: str, params: Mapping[str, Any], loc: Sequence[str | int]) -> None:
    """JSON values must fit the parameter's type (strings are coerced by the registry)."""
    from server.planners.registry import flat_params, parameter_table

    kinds = {p["name"]: p["type"] for p in parameter_table(cls)}
    for key, value in flat_params(dict(params)).items():
        kind = kinds.get(key)
        if kind is None or isinstance(value, str):
            continue  # unknown keys are reported by make_planner
        ok = {
            "bool": isinstance(value, bool),
            "int": isinstance(value, int) and not isinstance(value, bool),
            "float": isinstance(value, int | float) and not isinstance(value, bool),
        }.get(kind, True)
        if not ok:
            raise InvalidInput(
                f"planner '{name}': parameter '{key}' must be {kind}, got {value!r}",
                detail=[{"loc": [*loc, key], "msg": f"must be {kind}"}],
            )


def build_planner(
    name: str,
    params: Mapping[str, Any] | None = None,
    config_file: Path | None = None,
    *,
    loc: Sequence[str | int] = ("body", "parameters"),
) -> Any:
    """The planner ``name`` with ``params`` (``NotFound`` for an unknown name, ``InvalidInput``
    naming the parameter for a bad one or a learned planner without a usable checkpoint).

    ``loc`` is where the parameters came from, for the API's error detail.
    """
    from server.planners.registry import PlannerError, make_planner

    _check_types(_planner_class(name), name, params or {}, loc)
    try:
        return make_planner(name, dict(params or {}), config_file)
    except PlannerError as exc:
        raise InvalidInput(str(exc), detail=[{"loc": list(loc), "msg": str(exc)}]) from exc
    # bc / hybrid without a usable checkpoint (learn.checkpoints.CheckpointError, a
    # LookupError: caught by its base so that checking straight_line never imports torch)
    except LookupError as exc:
        raise InvalidInput(
            f"parameters.checkpoint: {exc}",
            detail=[{"loc": [*loc, "checkpoint"], "msg": str(exc)}],
        ) from exc


def build_spec(spec: PlannerSpec, *, loc: Sequence[str | int] = ("body", "parameters")) -> Any:
    """The planner a spec describes (errors as :func:`build_planner`)."""
    return build_planner(spec.name, dict(spec.overrides), spec.config_file, loc=loc)


BEV_LAYERS = ("costmap", "people", "lidar")  # what a bird's-eye view can draw besides plans


@dataclass(frozen=True)
class PreparedPlan:
    """A planner built and bound for one loaded scenario, not yet run (:func:`prepare_plan`)."""

    name: str
    scenario_id: int
    planner: Any
    scenario: Any  # server.data.scenarios.Scenario
    config_hash: str  # of the planner as bound (a learned planner's checkpoint included)

    @property
    def key(self) -> tuple[object, ...]:
        """What the plan's result depends on: the scenario (its id, bag and time, so a reused
        id of a re-ingested bag is another key) and the planner's configuration."""
        sc = self.scenario
        return (self.scenario_id, sc.bag_id, sc.t_ns, self.name, self.config_hash)


def prepare_plan(
    engine: Engine,
    name: str,
    scenario_id: int,
    params: Mapping[str, Any] | None = None,
    *,
    config_file: Path | None = None,
) -> PreparedPlan:
    """Build ``name`` with ``params``, load the scenario and bind a learned planner to its
    dataset's checkpoint (errors as :func:`build_planner`; ``NotFound`` for the scenario)."""
    from server.planners.base import config_hash
    from server.usecases.scenarios import load_scenario

    planner = build_planner(name, params, config_file)
    sc = load_scenario(engine, scenario_id)
    planner = _bind(planner, engine, sc)
    return PreparedPlan(name, scenario_id, planner, sc, config_hash(name, planner.config))


def run_plan(
    prepared: PreparedPlan, *, png: Path | None = None, eps_m: float | None = None
) -> dict[str, Any]:
    """Run a prepared plan and score it: the contract of :func:`plan_scenario`."""
    from server.eval.evaluate import score_plan
    from server.settings import get_settings

    eps = get_settings().eps_m if eps_m is None else eps_m
    name, sc, planner = prepared.name, prepared.scenario, prepared.planner
    result = planner.plan(sc)
    h = float(score_plan(result, sc.demo_robot)["hausdorff"])
    if png is not None:
        from server.eval.bev import render_bev

        render_bev(sc, {name: result}, png, scores={name: h})
    return {
        "scenario_id": prepared.scenario_id,
        "planner": name,
        "config_hash": prepared.config_hash,
        "path_robot": np.asarray(result.path_robot, dtype=float).round(4).tolist(),
        "hausdorff": finite(h),
        "compliant": h <= eps,
        "duration_s": result.duration_s,
        "status": result.status,
        "reason": result.reason,
        "failed": result.status == "failed",
        "synthetic": sc.synthetic,
        "checkpoint": _checkpoint(planner),
    }


def plan_scenario(
    engine: Engine,
    name: str,
    scenario_id: int,
    params: Mapping[str, Any] | None = None,
    *,
    config_file: Path | None = None,
    png: Path | None = None,
    eps_m: float | None = None,
) -> dict[str, Any]:
    """Run one planner on one scenario now (nothing stored) and score it by the one rule
    (``score_plan``); ``png`` also draws the bird's-eye view there (PNG, or SVG by suffix).

    Returns the contract of ``sidewalk plan --json`` / ``POST /planners/{name}/plan``:
    scenario_id, planner, config_hash, path_robot, hausdorff (null when failed), compliant
    (<= ``eps_m``, default the settings' ε; never when failed), duration_s, status, reason,
    failed, synthetic, checkpoint (bc / hybrid: the checkpoint used, as
    ``CheckpointInfo.to_dict``, with ``selected`` saying whether it was named or the newest;
    null for other planners).
    """
    prepared = prepare_plan(engine, name, scenario_id, params, config_file=config_file)
    return run_plan(prepared, png=png, eps_m=eps_m)


def _bind(planner: Any, engine: Engine, scenario: Any) -> Any:
    """A bc / hybrid planner built without a ``checkpoint`` parameter moves to the newest
    checkpoint of the scenario's dataset (server.learn.checkpoints.bind_to_scenario)."""
    if not hasattr(planner, "checkpoint_info"):
        return planner  # not a learned planner: torch need not be imported
    from server.learn.checkpoints import CheckpointError, bind_to_scenario

    try:
        return bind_to_scenario(planner, engine, scenario)
    except CheckpointError as exc:
        raise InvalidInput(f"parameters.checkpoint: {exc}") from exc


def _checkpoint(planner: Any) -> dict[str, Any] | None:
    """The checkpoint a learned planner used (name, content_hash, selected...), else None."""
    if not hasattr(planner, "checkpoint_info"):
        return None
    from server.learn.checkpoints import used_checkpoint

    info = used_checkpoint(planner)
    return None if info is None else info.to_dict()


def bev_png(
    engine: Engine, scenario_id: int, planners: Sequence[str], layers: Sequence[str]
) -> bytes:
    """The bird's-eye view PNG with the chosen planners run now and only the chosen layers
    (of ``BEV_LAYERS``; none: the demonstration and the plans only)."""
    from server.eval.bev import render_bev
    from server.eval.evaluate import score_plan
    from server.planners.base import LAYER_NAMES
    from server.usecases.scenarios import load_scenario

    bad = [layer for layer in layers if layer not in BEV_LAYERS]
    if bad:
        raise InvalidInput(
            f"unknown layer(s) {', '.join(bad)} (layers: {', '.join(BEV_LAYERS)})",
            detail=[{"loc": ["query", "layers"], "msg": f"unknown: {bad}"}],
        )
    built = {name: build_planner(name, loc=("query", "planners")) for name in planners}
    sc = load_scenario(engine, scenario_id, with_scans=True)
    plans, scores = {}, {}
    for name, planner in built.items():
        result = _bind(planner, engine, sc).plan(sc)
        scores[name] = float(score_plan(result, sc.demo_robot)["hausdorff"])
        # "lidar" is the scenario's scans, not a plan layer
        plans[name] = result.with_layers([k for k in layers if k in LAYER_NAMES])
    if "lidar" not in layers:
        sc = replace(sc, scans_robot=())
    # No lock: render_bev draws on its own Figure (no pyplot state), safe on API threads.
    with tempfile.TemporaryDirectory() as tmp:
        return render_bev(sc, plans, Path(tmp) / "bev.png", scores=scores).read_bytes()
