"""Checkpoint files and their ``Checkpoint`` rows: save atomically, find by name or id, load.

A checkpoint file (``home/checkpoints/<name>.pt``, ``torch.save`` of plain data) holds::

    format      CHECKPOINT_FORMAT
    kind        "bc" | "classifier" | "hybrid"
    nets        {"bc": {"spec": ModelSpec dict, "state_dict": ...}, "classifier": {...}}
                (a hybrid holds both: the D^N-trained BC and a copy of its classifier)
    meta        dataset, split id and bags, train config, BEV config, code version and model
                source hash, metrics, history (one dict per epoch), label planner config
    finished    False while training (the file is then a resume point), True at the end
    train_state optimiser state, epoch, best weights... (only while unfinished)

Files are written to a temporary name and renamed, so a crash never leaves half a file.
"""

from __future__ import annotations

import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from sqlalchemy.engine import Engine
from sqlmodel import Session, select
from torch import nn

from server.db.models import Checkpoint
from server.learn.models import make_net

CHECKPOINT_FORMAT = 1
NAME_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._-]*$")


class CheckpointError(LookupError):
    """Unknown or unusable checkpoint (the message lists the known ones)."""


@dataclass
class LoadedCheckpoint:
    """A checkpoint's networks (in eval mode) and its metadata."""

    name: str
    kind: str
    path: Path
    models: dict[str, nn.Module]  # "bc" and/or "classifier"
    meta: dict[str, Any]

    @property
    def model(self) -> nn.Module:
        """The single network of a bc or classifier checkpoint."""
        if len(self.models) != 1:
            msg = f"checkpoint '{self.name}' holds {sorted(self.models)}; pick one from .models"
            raise CheckpointError(msg)
        return next(iter(self.models.values()))


def checkpoint_path(home: Path, name: str) -> Path:
    """Where checkpoint ``name`` lives."""
    if not NAME_RE.match(name):
        msg = f"checkpoint name {name!r} must be letters, digits, '.', '_' or '-'"
        raise ValueError(msg)
    return home / "checkpoints" / f"{name}.pt"


def save_file(payload: dict[str, Any], path: Path) -> None:
    """``torch.save`` to a temporary file, then rename over ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    try:
        torch.save(payload, tmp)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def read_file(path: Path) -> dict[str, Any]:
    """The payload of a checkpoint file (plain tensors and containers only)."""
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except (OSError, RuntimeError) as exc:
        raise CheckpointError(f"{path}: cannot read checkpoint ({exc})") from exc
    if not isinstance(payload, dict) or payload.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(f"{path}: not a Sidewalk checkpoint (format {CHECKPOINT_FORMAT})")
    return payload


def net_payload(kind: str, net: nn.Module) -> dict[str, Any]:
    """One network as plain data."""
    spec = net.spec.to_dict()  # type: ignore[union-attr]
    return {"kind": kind, "spec": spec, "state_dict": net.state_dict()}


def nets_from_payload(payload: dict[str, Any], device: str = "cpu") -> dict[str, nn.Module]:
    """Rebuild the networks of a payload, weights loaded, in eval mode."""
    out: dict[str, nn.Module] = {}
    for role, item in payload["nets"].items():
        net = make_net(item["kind"], item["spec"])
        net.load_state_dict(item["state_dict"])
        out[role] = net.to(device).eval()
    return out


def register(
    engine: Engine,
    *,
    name: str,
    kind: str,
    dataset_id: int,
    split_id: int | None,
    path_rel: str,
    config: dict[str, Any],
    metrics: dict[str, Any],
    code_version: str,
) -> Checkpoint:
    """Insert or update the ``Checkpoint`` row of ``name``."""
    with Session(engine) as session:
        row = session.exec(select(Checkpoint).where(Checkpoint.name == name)).first()
        if row is None:
            row = Checkpoint(
                name=name,
                kind=kind,
                dataset_id=dataset_id,
                path=path_rel,
                config=config,
                code_version=code_version,
            )
        row.kind, row.dataset_id, row.split_id, row.path = kind, dataset_id, split_id, path_rel
        row.config, row.metrics, row.code_version = config, metrics, code_version
        session.add(row)
        session.commit()
        session.refresh(row)
        session.expunge(row)
    return row


def find_checkpoint(engine: Engine, name_or_id: str | int, kind: str | None = None) -> Checkpoint:
    """The row of a checkpoint by name (or numeric id); errors list the known checkpoints."""
    key = str(name_or_id).strip()
    if not key:
        raise CheckpointError(f"no checkpoint given{_known(engine, kind)}")
    with Session(engine) as session:
        row = session.exec(select(Checkpoint).where(Checkpoint.name == key)).first()
        if row is None and key.isdigit():
            row = session.get(Checkpoint, int(key))
        if row is not None:
            session.expunge(row)
    if row is None:
        raise CheckpointError(f"no checkpoint named '{key}'{_known(engine, kind)}")
    if kind is not None and row.kind != kind:
        known = _known(engine, kind)
        msg = f"checkpoint '{row.name}' is a {row.kind} checkpoint, not {kind}{known}"
        raise CheckpointError(msg)
    return row


def _known(engine: Engine, kind: str | None) -> str:
    with Session(engine) as session:
        q = select(Checkpoint.name, Checkpoint.kind).order_by(Checkpoint.id)
        rows = session.exec(q).all()
    names = [f"{n} ({k})" for n, k in rows if kind is None or k == kind]
    what = f"{kind} checkpoints" if kind else "checkpoints"
    hint = "" if names else "; train one with `sidewalk train`"
    return f" (known {what}: {', '.join(names) or 'none'}{hint})"


def load_checkpoint(
    engine: Engine, home: Path, name_or_id: str | int, *, device: str = "cpu"
) -> LoadedCheckpoint:
    """A registered checkpoint's networks and metadata."""
    row = find_checkpoint(engine, name_or_id)
    path = home / row.path
    if not path.is_file():
        raise CheckpointError(f"checkpoint '{row.name}' is registered but {path} is missing")
    payload = read_file(path)
    if not payload.get("finished", False):
        msg = f"checkpoint '{row.name}' is unfinished (training was interrupted); resume it"
        raise CheckpointError(msg)
    return LoadedCheckpoint(
        name=row.name,
        kind=payload["kind"],
        path=path,
        models=nets_from_payload(payload, device),
        meta=payload["meta"],
    )
