"""Behaviour cloning as a planner: a trained BCNet's K waypoints, from (0, 0) to near the goal.

The checkpoint is found by name or id in the ``Checkpoint`` table of the settings' database
(planners run inside ``evaluate`` worker processes, so they look it up themselves). A ``bc``
checkpoint gives the BC trained on the whole training split; a ``hybrid`` checkpoint gives its
BC trained on the non-compliant subset D^N only. Without a ``checkpoint`` parameter the newest
``bc`` checkpoint is used; callers that know the scenario's dataset narrow that to the newest
of the dataset with :meth:`BCPlanner.bind_to_dataset`.

A built planner's config is pinned to what it loaded: ``checkpoint`` is the checkpoint's name
and ``checkpoint_sha256`` its content hash, so the planner config hash (the key of stored
results) changes when a checkpoint is retrained under the same name, and an evaluate worker
given the pinned config refuses a file whose content changed since. ``device`` is left out of
the hash. Loaded networks are cached per process, keyed by file path, modification time and
size, so a retrained checkpoint is picked up.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from functools import lru_cache
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch
from sqlalchemy.engine import Engine
from sqlmodel import Session
from torch import nn

from server.data.scenarios import Scenario
from server.learn.bev import BEVConfig, scenario_bev, scenario_state
from server.learn.checkpoints import (
    CheckpointError,
    CheckpointInfo,
    bind_to_dataset,
    checkpoint_info,
    content_hash,
    nets_from_payload,
    read_file,
    resolve_checkpoint,
)
from server.planners.base import (
    NOT_HASHED,
    PlanLayers,
    PlanResult,
    check_spacing,
    densify_path,
)


@dataclass(frozen=True)
class BCConfig:
    """Parameters of the BC planner."""

    checkpoint: str = ""  # name or id of a bc (or hybrid) checkpoint ("" : the newest bc one)
    checkpoint_sha256: str = ""  # content hash the checkpoint must have ("" : set when built)
    device: str = field(default="cpu", metadata=NOT_HASHED)  # torch device for inference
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
    content_hash: str  # of the file as loaded (server.learn.checkpoints.content_hash)


@lru_cache(maxsize=8)
def _load(path: str, mtime_ns: int, size: int, device: str) -> LoadedNets:  # noqa: ARG001 - key
    payload = read_file(Path(path))
    if not payload.get("finished", False):
        raise CheckpointError(f"{path}: unfinished checkpoint (training was interrupted)")
    nets = nets_from_payload(payload, device)
    bev = {role: BEVConfig(**item["bev"]) for role, item in payload["nets"].items()}
    name = payload["meta"]["name"]
    return LoadedNets(name, payload["kind"], nets, bev, payload["meta"], content_hash(payload))


def load_nets(
    name_or_id: str, kinds: tuple[str, ...], device: str = "cpu", *, sha256: str = ""
) -> tuple[LoadedNets, CheckpointInfo]:
    """The cached networks of a registered checkpoint whose kind is one of ``kinds`` and how
    it was picked. ``name_or_id`` "" picks the newest checkpoint of kind ``kinds[0]``;
    ``sha256`` (when set) is the content hash the checkpoint must have."""
    from server.db.engine import get_engine
    from server.settings import get_settings

    engine = get_engine()
    if str(name_or_id).strip():
        info = checkpoint_info(engine, name_or_id)
    else:
        info = resolve_checkpoint(engine, kinds[0], None)
    if info.kind not in kinds:
        msg = f"checkpoint '{info.name}' is a {info.kind} checkpoint; this planner needs " + (
            " or ".join(kinds)
        )
        raise CheckpointError(msg)
    path = get_settings().home / info.path
    if not path.is_file():
        raise CheckpointError(f"checkpoint '{info.name}' is registered but {path} is missing")
    stat = path.stat()
    nets = _load(str(path), stat.st_mtime_ns, stat.st_size, device)
    if sha256 and nets.content_hash != sha256:
        msg = (
            f"checkpoint '{info.name}' has changed (content sha256 {nets.content_hash[:12]}, "
            f"this planner config wants {sha256[:12]}): it was retrained; build the planner "
            "again (e.g. rerun the evaluation) to use the new content"
        )
        raise CheckpointError(msg)
    return nets, replace(info, content_hash=nets.content_hash)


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
    checkpoint_kind: ClassVar[str] = "bc"  # what an empty ``checkpoint`` resolves to

    def __init__(self, config: BCConfig | None = None) -> None:
        config = config or BCConfig()
        self._nets, self.checkpoint_info = load_nets(
            config.checkpoint, ("bc", "hybrid"), config.device, sha256=config.checkpoint_sha256
        )
        self.config = replace(
            config, checkpoint=self.checkpoint_info.name, checkpoint_sha256=self._nets.content_hash
        )

    def bind_to_dataset(self, engine: Engine | Session, dataset: str | int) -> BCPlanner:
        """This planner, or built without a ``checkpoint`` parameter, the same on the newest
        checkpoint of ``dataset`` (batch evaluation calls it without importing this layer)."""
        return bind_to_dataset(self, engine, dataset)

    def plan(self, scenario: Scenario) -> PlanResult:
        t0 = time.perf_counter()
        bev = self._nets.bev["bc"]
        path = bc_waypoints(self._nets.nets["bc"], net_inputs(scenario, bev, self.config.device))
        path = densify_path(path, self.config.spacing_m)
        layers = PlanLayers(checkpoint=self._nets.name)
        if not np.isfinite(path).all():
            reason = f"checkpoint '{self._nets.name}' predicted non-finite waypoints"
            return PlanResult.failure(reason, time.perf_counter() - t0, layers)
        return PlanResult(path, time.perf_counter() - t0, layers=layers)
