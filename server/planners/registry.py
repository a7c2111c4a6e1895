"""Find planners through the ``sidewalk.planners`` entry-point group and build them."""

from __future__ import annotations

import dataclasses
import json
from importlib.metadata import entry_points
from pathlib import Path
from typing import Any

import yaml

from server.planners.base import Planner

GROUP = "sidewalk.planners"


class PlannerError(ValueError):
    """Unknown planner or bad parameters (the message says which and why)."""


def available_planners() -> dict[str, type]:
    """Planner name -> class, from every installed package's entry points."""
    found: dict[str, type] = {}
    for ep in entry_points(group=GROUP):
        try:
            found[ep.name] = ep.load()
        except Exception as exc:  # a broken plugin must not hide the others
            msg = f"planner entry point '{ep.name}' ({ep.value}) failed to load: {exc}"
            raise PlannerError(msg) from exc
    return dict(sorted(found.items()))


def parameter_table(cls: type) -> list[dict[str, Any]]:
    """Name, type, default and comment-free description of each parameter of a planner."""
    return [
        {"name": f.name, "type": str(f.type), "default": f.default}
        for f in dataclasses.fields(cls.Config)  # type: ignore[attr-defined]
    ]


def _coerce(field_type: Any, default: Any, raw: Any, where: str) -> Any:
    if not isinstance(raw, str):
        return raw
    kind = type(default) if default is not dataclasses.MISSING else None
    try:
        if kind is bool:
            if raw.lower() in {"true", "1", "yes"}:
                return True
            if raw.lower() in {"false", "0", "no"}:
                return False
            raise ValueError(raw)
        if kind in (int, float):
            return kind(raw)
        if kind in (list, tuple, dict):
            return json.loads(raw)
    except (ValueError, json.JSONDecodeError) as exc:
        msg = f"{where}: cannot read {raw!r} as {kind.__name__ if kind else field_type}"
        raise PlannerError(msg) from exc
    return raw


def make_planner(
    name: str, overrides: dict[str, Any] | None = None, config_file: Path | None = None
) -> Planner:
    """Build planner ``name``: defaults, then ``config_file`` (YAML/JSON), then ``overrides``.

    The file holds ``parameter: value`` pairs, optionally under a key named after the planner.
    """
    planners = available_planners()
    if name not in planners:
        msg = f"unknown planner '{name}' (available: {', '.join(planners) or 'none'})"
        raise PlannerError(msg)
    cls = planners[name]
    params: dict[str, Any] = {}
    if config_file is not None:
        try:
            loaded = yaml.safe_load(config_file.read_text()) or {}
        except (OSError, yaml.YAMLError) as exc:
            msg = f"{config_file}: cannot read planner config ({exc})"
            raise PlannerError(msg) from exc
        if not isinstance(loaded, dict):
            msg = f"{config_file}: expected a mapping of parameter: value"
            raise PlannerError(msg)
        section = loaded.get(name)
        params.update(section if isinstance(section, dict) else loaded)
    params.update(overrides or {})
    fields = {f.name: f for f in dataclasses.fields(cls.Config)}
    unknown = sorted(set(params) - set(fields))
    if unknown:
        msg = (
            f"planner '{name}' has no parameter(s) {', '.join(unknown)} "
            f"(parameters: {', '.join(fields)})"
        )
        raise PlannerError(msg)
    values = {
        k: _coerce(fields[k].type, fields[k].default, v, f"{name}.{k}") for k, v in params.items()
    }
    try:
        config = cls.Config(**values)
    except (TypeError, ValueError) as exc:
        msg = f"planner '{name}': {exc}"
        raise PlannerError(msg) from exc
    return cls(config)


def parse_set(pairs: list[str]) -> dict[str, str]:
    """``["key=value", ...]`` from ``--set`` options."""
    out: dict[str, str] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key.strip():
            msg = f"--set expects key=value, got {pair!r}"
            raise PlannerError(msg)
        out[key.strip()] = value.strip()
    return out
