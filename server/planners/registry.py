"""Find planners through the ``sidewalk.planners`` entry-point group and build them."""

from __future__ import annotations

import dataclasses
import json
from importlib.metadata import EntryPoint, entry_points
from pathlib import Path
from typing import Any

import yaml

from server.planners.base import Planner

GROUP = "sidewalk.planners"


class PlannerError(ValueError):
    """Unknown planner or bad parameters (the message says which and why)."""


def _entry_points() -> dict[str, EntryPoint]:
    """Planner name -> its (unloaded) entry point, from every installed package."""
    return {ep.name: ep for ep in sorted(entry_points(group=GROUP), key=lambda ep: ep.name)}


def _load(ep: EntryPoint) -> type:
    try:
        cls = ep.load()
    except Exception as exc:  # a plugin's own error, whatever it is, reported as the plugin's
        msg = f"planner entry point '{ep.name}' ({ep.value}) failed to load: {exc}"
        raise PlannerError(msg) from exc
    if not isinstance(cls, type):
        msg = f"planner entry point '{ep.name}' ({ep.value}) is not a class"
        raise PlannerError(msg)
    return cls


def planner_names() -> list[str]:
    """The names of the installed planners, sorted, without importing any of them."""
    return list(_entry_points())


def planner_class(name: str) -> type:
    """The class of planner ``name``; only its own module is imported (building the
    straight-line baseline must not import torch for the learned planners)."""
    found = _entry_points()
    if name not in found:
        msg = f"unknown planner '{name}' (available: {', '.join(found) or 'none'})"
        raise PlannerError(msg)
    return _load(found[name])


def available_planners() -> dict[str, type]:
    """Planner name -> class for every installed planner: imports them all (torch included),
    so for listings; to build or check one planner, use ``planner_class``."""
    return {name: _load(ep) for name, ep in _entry_points().items()}


def parameter_table(cls: type) -> list[dict[str, Any]]:
    """Every parameter of a planner (nested configs flattened as ``group.name``)."""
    return _flatten(cls.Config())


def _flatten(config: Any, prefix: str = "") -> list[dict[str, Any]]:
    rows: list[dict[str, Any]] = []
    for f in dataclasses.fields(config):
        value = getattr(config, f.name)
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            rows += _flatten(value, f"{prefix}{f.name}.")
        else:
            rows.append(
                {"name": f"{prefix}{f.name}", "type": type(value).__name__, "default": value}
            )
    return rows


def parameter_names(cls: type) -> set[str]:
    """Dotted names accepted by ``--set`` for a planner."""
    return {row["name"] for row in parameter_table(cls)}


def _coerce(current: Any, raw: Any, where: str) -> Any:
    """``raw`` (a string from --set, or a YAML value) as the type of the current value."""
    if not isinstance(raw, str) or isinstance(current, str):
        return raw
    kind = type(current)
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
            return kind(json.loads(raw))
        if current is None:
            return yaml.safe_load(raw)
    except (ValueError, TypeError, json.JSONDecodeError, yaml.YAMLError) as exc:
        msg = f"{where}: cannot read {raw!r} as {kind.__name__}"
        raise PlannerError(msg) from exc
    return raw


def flat_params(params: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings (from a YAML file) as dotted keys."""
    out: dict[str, Any] = {}
    for k, v in params.items():
        if isinstance(v, dict):
            out.update(flat_params(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def apply_overrides(config: Any, params: dict[str, Any], where: str) -> Any:
    """A copy of a (nested) frozen config with dotted-key overrides applied and validated."""
    groups: dict[str, dict[str, Any]] = {}
    direct: dict[str, Any] = {}
    names = {f.name for f in dataclasses.fields(config)}
    for key, value in params.items():
        head, dot, rest = key.partition(".")
        if head not in names:
            msg = f"{where} has no parameter '{key}' (parameters: {', '.join(sorted(names))})"
            raise PlannerError(msg)
        current = getattr(config, head)
        if dot:
            if not dataclasses.is_dataclass(current):
                msg = f"{where}.{head} is not a parameter group, so '{key}' is not a parameter"
                raise PlannerError(msg)
            groups.setdefault(head, {})[rest] = value
        elif dataclasses.is_dataclass(current) and not isinstance(current, type):
            msg = f"{where}.{head} is a parameter group: set its fields as {head}.NAME=VALUE"
            raise PlannerError(msg)
        else:
            direct[head] = _coerce(current, value, f"{where}.{head}")
    for head, sub in groups.items():
        direct[head] = apply_overrides(getattr(config, head), sub, f"{where}.{head}")
    try:
        return dataclasses.replace(config, **direct)
    except (TypeError, ValueError) as exc:
        msg = f"{where}: {exc}"
        raise PlannerError(msg) from exc


def make_planner(
    name: str, overrides: dict[str, Any] | None = None, config_file: Path | None = None
) -> Planner:
    """Build planner ``name``: defaults, then ``config_file`` (YAML/JSON), then ``overrides``.

    The file holds ``parameter: value`` pairs (nested mappings for parameter groups),
    optionally under a key named after the planner. Override keys are dotted for groups,
    e.g. ``costmap.resolution_m``.
    """
    cls = planner_class(name)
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
        params.update(flat_params(section if isinstance(section, dict) else loaded))
    params.update(flat_params(overrides or {}))
    try:
        default = cls.Config()
    except (TypeError, ValueError) as exc:
        msg = f"planner '{name}': its Config has no usable defaults ({exc})"
        raise PlannerError(msg) from exc
    try:
        config = apply_overrides(default, params, f"planner '{name}'")
    except PlannerError as exc:
        if "has no parameter" in str(exc):
            msg = f"{exc}; `sidewalk planners` lists every parameter"
            raise PlannerError(msg) from exc
        raise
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
