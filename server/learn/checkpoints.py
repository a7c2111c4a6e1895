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

A checkpoint's identity is its content hash (:func:`content_hash`: SHA-256 of the kind, the
training config and every network's spec, BEV config and weights), stored in the file's meta
and in the ``Checkpoint`` row. The name is a label: retraining under the same name gives new
content, hence a new hash, and the learned planners key their results on it.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from dataclasses import dataclass, replace
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Literal, TypeVar

import torch
from sqlalchemy.engine import Engine
from sqlmodel import Session, col, select
from torch import nn

from server.db.models import Bag, Checkpoint, Dataset
from server.learn.models import ModelSpec, make_net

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


def content_hash(payload: dict[str, Any]) -> str:
    """SHA-256 of what a checkpoint computes: kind, training config (less ``device``, which
    does not change what was learned) and each network's kind, spec, BEV config and weights.

    Metadata that varies between identical runs (timings, the cache folder, the code version)
    is left out, so two bit-identical trainings have the same hash.
    """
    h = hashlib.sha256()

    def put(obj: Any) -> None:
        h.update(json.dumps(obj, sort_keys=True, default=str).encode())
        h.update(b"\0")

    config = dict(payload.get("meta", {}).get("config", {}))
    config.pop("device", None)
    put({"kind": payload["kind"], "config": config})
    for role in sorted(payload["nets"]):
        item = payload["nets"][role]
        put({"role": role, "kind": item["kind"], "spec": item["spec"], "bev": item.get("bev")})
        for key in sorted(item["state_dict"]):
            t = item["state_dict"][key].detach().cpu().contiguous()
            put({"tensor": key, "dtype": str(t.dtype), "shape": list(t.shape)})
            h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes())
    return h.hexdigest()


def net_payload(kind: str, net: nn.Module) -> dict[str, Any]:
    """One network as plain data."""
    spec = net.spec
    assert isinstance(spec, ModelSpec)  # every network of server.learn.models carries one
    return {"kind": kind, "spec": spec.to_dict(), "state_dict": net.state_dict()}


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
    content_hash: str,
) -> Checkpoint:
    """Insert or update the ``Checkpoint`` row of ``name``.

    New content under an existing name (a retrain) moves ``created_at`` to now, so "the newest
    checkpoint" is the most recently trained one.
    """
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
        elif row.content_hash != content_hash:
            row.created_at = datetime.now(UTC)
        row.kind, row.dataset_id, row.split_id, row.path = kind, dataset_id, split_id, path_rel
        row.config, row.metrics, row.code_version = config, metrics, code_version
        row.content_hash = content_hash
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
        q = select(Checkpoint.name, Checkpoint.kind).order_by(col(Checkpoint.id))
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


# ---------------------------------------------------------------- default checkpoints


Selection = Literal["parameter", "newest of dataset", "newest"]


@dataclass(frozen=True)
class CheckpointInfo:
    """A registered checkpoint and how it was picked."""

    id: int
    name: str
    kind: str
    dataset: str  # the dataset it was trained on
    path: str  # the file, relative to SIDEWALK_HOME
    content_hash: str | None  # None for a row registered before content hashes existed
    created_at: datetime
    selected: Selection  # named by the checkpoint parameter, or the newest of its kind

    @property
    def auto(self) -> bool:
        """True when no checkpoint was named and this one was chosen as the newest."""
        return self.selected != "parameter"

    def describe(self, for_dataset: str | None = None) -> str:
        """One line for users, e.g. "bc checkpoint 'bc-x' (newest bc of dataset 'campus')"."""
        what = f"{self.kind} checkpoint '{self.name}'"
        if self.selected == "parameter":
            return what
        if self.selected == "newest of dataset":
            return f"{what} (the newest {self.kind} checkpoint of dataset '{self.dataset}')"
        none_for = f"none of dataset '{for_dataset}', " if for_dataset else ""
        return f"{what} ({none_for}the newest {self.kind} checkpoint, trained on '{self.dataset}')"

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (API and CLI results)."""
        return {
            "id": self.id,
            "name": self.name,
            "kind": self.kind,
            "dataset": self.dataset,
            "content_hash": self.content_hash,
            "created_at": self.created_at.isoformat(),
            "selected": self.selected,
            "description": self.describe(),
        }


def _info(session: Session, row: Checkpoint, selected: Selection) -> CheckpointInfo:
    assert row.id is not None
    ds = session.get(Dataset, row.dataset_id)
    return CheckpointInfo(
        id=row.id,
        name=row.name,
        kind=row.kind,
        dataset=ds.name if ds is not None else f"#{row.dataset_id}",
        path=row.path,
        content_hash=row.content_hash,
        created_at=row.created_at,
        selected=selected,
    )


def checkpoint_info(engine: Engine, name_or_id: str | int) -> CheckpointInfo:
    """The :class:`CheckpointInfo` of a named checkpoint (errors as :func:`find_checkpoint`)."""
    row = find_checkpoint(engine, name_or_id)
    with Session(engine) as session:
        return _info(session, row, "parameter")


def resolve_checkpoint(
    engine_or_session: Engine | Session, kind: str, dataset: str | int | None
) -> CheckpointInfo:
    """The newest ``kind`` checkpoint trained on ``dataset`` (a name or id), else the newest
    ``kind`` checkpoint of any dataset; newest = most recently trained.

    This is what a bc or hybrid planner without a ``checkpoint`` parameter uses. Raises
    :class:`CheckpointError` when no ``kind`` checkpoint exists at all.
    """
    if isinstance(engine_or_session, Session):
        return _resolve(engine_or_session, kind, dataset)
    with Session(engine_or_session) as session:
        return _resolve(session, kind, dataset)


def _resolve(session: Session, kind: str, dataset: str | int | None) -> CheckpointInfo:
    newest = (col(Checkpoint.created_at).desc(), col(Checkpoint.id).desc())
    ds_id = dataset if isinstance(dataset, int) else None
    if isinstance(dataset, str) and dataset:
        ds_id = session.exec(select(Dataset.id).where(Dataset.name == dataset)).first()
    of_kind = select(Checkpoint).where(Checkpoint.kind == kind)
    if ds_id is not None:
        found = session.exec(of_kind.where(Checkpoint.dataset_id == ds_id).order_by(*newest))
        row = found.first()
        if row is not None:
            return _info(session, row, "newest of dataset")
    row = session.exec(of_kind.order_by(*newest)).first()
    if row is None:
        msg = f"no {kind} checkpoint; train one with `sidewalk train {kind} --dataset NAME`"
        raise CheckpointError(msg)
    return _info(session, row, "newest")


P = TypeVar("P")


def bind_to_dataset(planner: P, engine: Engine | Session, dataset: str | int) -> P:
    """``planner`` itself, or, for a learned planner built without a ``checkpoint`` parameter
    (it then took the newest checkpoint of any dataset), the same planner rebuilt on the
    newest checkpoint of its kind for ``dataset`` (see :func:`resolve_checkpoint`).

    Call it wherever the dataset is known (plan, bev, evaluate): a learned planner exposes
    ``checkpoint_kind`` (class attribute) and ``checkpoint_info`` (a :class:`CheckpointInfo`),
    and its config has ``checkpoint`` and ``checkpoint_sha256`` fields.
    """
    learned: Any = planner
    info = getattr(learned, "checkpoint_info", None)
    if not isinstance(info, CheckpointInfo) or not info.auto:
        return planner
    chosen = resolve_checkpoint(engine, learned.checkpoint_kind, dataset)
    if chosen.id == info.id:  # already on it: only say why it is the one
        learned.checkpoint_info = replace(info, selected=chosen.selected)
        return planner
    config = replace(learned.config, checkpoint=chosen.name, checkpoint_sha256="")
    rebound = type(learned)(config)
    rebound.checkpoint_info = replace(rebound.checkpoint_info, selected=chosen.selected)
    return rebound


def bind_to_scenario(planner: P, engine: Engine, scenario: Any) -> P:
    """:func:`bind_to_dataset` with the dataset of ``scenario``'s bag (``scenario.bag_id``;
    a scenario without one leaves the planner as it is)."""
    bag_id = getattr(scenario, "bag_id", None)
    if bag_id is None or getattr(planner, "checkpoint_info", None) is None:
        return planner
    with Session(engine) as session:
        bag = session.get(Bag, int(bag_id))
        if bag is None:
            return planner
        return bind_to_dataset(planner, session, bag.dataset_id)


def used_checkpoint(planner: Any) -> CheckpointInfo | None:
    """The checkpoint a learned planner loaded (None for any other planner)."""
    info = getattr(planner, "checkpoint_info", None)
    return info if isinstance(info, CheckpointInfo) else None


def pinned_params(planner: Any) -> dict[str, str]:
    """``{"checkpoint": name, "checkpoint_sha256": hash}`` of a learned planner (else {}):
    parameters that rebuild it on exactly the content it loaded, e.g. for a queued job."""
    info = used_checkpoint(planner)
    if info is None:
        return {}
    return {"checkpoint": info.name, "checkpoint_sha256": str(info.content_hash or "")}
