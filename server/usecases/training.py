"""Train the learned planners and list their checkpoints (``sidewalk train``,
``sidewalk checkpoints``, the demo's learning stage)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

from sqlalchemy.engine import Engine

from server.learn.train import TrainConfig, TrainEvent
from server.usecases.errors import InvalidInput, NotFound


def training_config(
    params: Mapping[str, Any] | None = None,
    set_pairs: Sequence[str] = (),
    config_file: Path | None = None,
) -> TrainConfig:
    """Training parameters: defaults, then ``config_file`` (YAML/JSON mapping), then
    ``params``, then ``--set key=value`` pairs; ε defaults to the settings'. ``InvalidInput``
    names the file or parameter."""
    import yaml

    from server.planners.registry import PlannerError, apply_overrides, flat_params, parse_set
    from server.settings import get_settings

    merged: dict[str, Any] = {"epsilon_m": get_settings().eps_m}
    try:
        if config_file is not None:
            loaded = yaml.safe_load(config_file.read_text()) or {}
            if not isinstance(loaded, dict):
                raise InvalidInput(f"{config_file}: expected a mapping of parameter: value")
            merged.update(loaded)
        merged.update(params or {})
        merged.update(parse_set(list(set_pairs)))
        return apply_overrides(TrainConfig(), flat_params(merged), "train")
    except (OSError, yaml.YAMLError) as exc:
        raise InvalidInput(f"{config_file}: cannot read training parameters ({exc})") from exc
    except PlannerError as exc:
        raise InvalidInput(str(exc)) from exc


def train(
    engine: Engine,
    kind: str,
    dataset: str,
    *,
    config: TrainConfig | None = None,
    name: str | None = None,
    split: str = "default",
    resume: bool = True,
    progress: Callable[[TrainEvent], None] | None = None,
) -> dict[str, Any]:
    """Train (or resume, or return the finished) ``kind`` model on ``dataset``'s train split
    and register its checkpoint; returns the record ``sidewalk train --json`` prints (id,
    name, kind, path under SIDEWALK_HOME, metrics)."""
    from sqlmodel import Session

    from server.learn.train import KINDS, TrainError, train_model
    from server.settings import get_settings
    from server.usecases.datasets import find_dataset

    if kind not in KINDS:
        raise InvalidInput(f"KIND must be one of {', '.join(KINDS)} (got '{kind}')")
    cfg = config or training_config()
    with Session(engine) as session:
        find_dataset(session, dataset)
        if cfg.ood_dataset:
            find_dataset(session, cfg.ood_dataset)
    try:
        ckpt = train_model(
            kind,
            engine=engine,
            home=get_settings().home,
            dataset=dataset,
            name=name,
            config=cfg,
            split=split,
            progress=progress,
            resume=resume,
        )
    except LookupError as exc:  # a checkpoint or split that is not there
        raise NotFound(str(exc)) from exc
    except (TrainError, ValueError) as exc:
        raise InvalidInput(str(exc)) from exc
    return {
        "id": ckpt.id,
        "name": ckpt.name,
        "kind": ckpt.kind,
        "path": ckpt.path,
        "metrics": ckpt.metrics,
    }


def list_checkpoints(engine: Engine) -> list[dict[str, Any]]:
    """The registered checkpoints (planners load them by name or id)."""
    from sqlmodel import Session, select

    from server.db.models import Checkpoint, Dataset

    with Session(engine) as session:
        rows = session.exec(select(Checkpoint, Dataset.name).join(Dataset)).all()
    return [
        {
            "id": c.id,
            "name": c.name,
            "kind": c.kind,
            "dataset": d,
            "path": c.path,
            "content_hash": c.content_hash,  # None for checkpoints registered before 0008
            "created_at": c.created_at.isoformat(),
            "code_version": c.code_version,
        }
        for c, d in rows
    ]
