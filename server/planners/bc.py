"""Behaviour cloning as a planner: a trained BCNet's K waypoints, from (0, 0) to near the goal.

The checkpoint is found by name or id in the ``Checkpoint`` table of the settings' database
(planners run inside ``evaluate`` worker processes, so they look it up themselves). A ``bc``
checkpoint gives the BC trained on the whole training split; a ``hybrid`` checkpoint gives its
BC trained on the non-compliant subset D^N only. Loaded networks are cached per process, keyed
by file path and modification time, so a retrained checkpoint is picked up.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from torch import nn

from server.data.scenarios import Scenario
from server.learn.bev import BEVConfig, scenario_bev, scenario_state
from server.learn.checkpoints import CheckpointError, find_checkpoint, nets_from_payload, read_file
from server.planners.base import PlanResult, check_spacing, densify_path


@dataclass(frozen=True)
class BCConfig:
    """Parameters of the BC planner."""

    checkpoint: str = ""  # name or id of a bc (or hybrid) checkpoint; required
    device: str = "cpu"  # torch device for inference ("cuda" where available)
    spacing_m: float = 0.05  # m; the K waypoints are densified to this (0: raw waypoints)

    def __post_init__(self) -> None:
        check_spacing(self.spacing_m)


@dataclass(frozen=True)
class LoadedNets:
    """Networks of one checkpoint file with the BEV config each one was trained on."""

    name: str
    kind: str
    nets: dict[str, nn.Module]
    bev: dict[str, BEVConfig]
    meta: dict[str, Any]


@lru_cache(maxsize=8)
def _load(path: str, mtime_ns: int, device: str) -> LoadedNets:  # noqa: ARG001 - cache key
    payload = read_file(Path(path))
    if not payload.get("finished", False):
        raise CheckpointError(f"{path}: unfinished checkpoint (training was interrupted)")
    nets = nets_from_payload(payload, device)
    bev = {role: BEVConfig(**item["bev"]) for role, item in payload["nets"].items()}
    return LoadedNets(payload["meta"]["name"], payload["kind"], nets, bev, payload["meta"])


def load_nets(name_or_id: str, kinds: tuple[str, ...], device: str = "cpu") -> LoadedNets:
    """The cached networks of a registered checkpoint whose kind is one of ``kinds``."""
    from server.db.engine import get_engine
    from server.settings import get_settings

    if not str(name_or_id).strip():
        engine = get_engine()
        try:
            find_checkpoint(engine, "", kind=kinds[0])
        except CheckpointError as exc:
            msg = f"set the checkpoint parameter (--set checkpoint=NAME): {exc}"
            raise CheckpointError(msg) from exc
    row = find_checkpoint(get_engine(), name_or_id)
    if row.kind not in kinds:
        msg = f"checkpoint '{row.name}' is a {row.kind} checkpoint; this planner needs " + (
            " or ".join(kinds)
        )
        raise CheckpointError(msg)
    path = get_settings().home / row.path
    if not path.is_file():
        raise CheckpointError(f"checkpoint '{row.name}' is registered but {path} is missing")
    return _load(str(path), path.stat().st_mtime_ns, device)


def net_inputs(
    scenario: Scenario, bev: BEVConfig, device: str = "cpu"
) -> tuple[torch.Tensor, torch.Tensor]:
    """Batch-1 (BEV, state) tensors of a scenario."""
    grid = torch.from_numpy(scenario_bev(scenario, bev))[None].to(device)
    state = torch.from_numpy(scenario_state(scenario, bev))[None].to(device)
    return grid, state


@torch.no_grad()
def bc_waypoints(net: nn.Module, inputs: tuple[torch.Tensor, torch.Tensor]) -> np.ndarray:
    """(K + 1, 2) float64 path: (0, 0) then the network's K waypoints (robot frame, m)."""
    w = net(*inputs)[0].double().cpu().numpy()
    return np.vstack([np.zeros((1, 2)), w])


class BCPlanner:
    """A trained BCNet."""

    name: ClassVar[str] = "bc"
    Config = BCConfig

    def __init__(self, config: BCConfig | None = None) -> None:
        self.config = config or BCConfig()
        self._nets = load_nets(self.config.checkpoint, ("bc", "hybrid"), self.config.device)

    def plan(self, scenario: Scenario) -> PlanResult:
        t0 = time.perf_counter()
        bev = self._nets.bev["bc"]
        path = bc_waypoints(self._nets.nets["bc"], net_inputs(scenario, bev, self.config.device))
        path = densify_path(path, self.config.spacing_m)
        return PlanResult(path, time.perf_counter() - t0, {"checkpoint": self._nets.name})
