"""Training of the paper's learned parts: BC, the move_base-compliance classifier, the hybrid.

- ``bc``: a BCNet on every scenario of the training split (L2 on waypoints, or a soft
  Hausdorff loss).
- ``classifier``: a ClassifierNet on c_t = 1 iff the stored move_base Hausdorff <= epsilon
  (class-weighted cross-entropy); scenarios without a move_base score are left out.
- ``hybrid``: a BCNet on the non-compliant subset D^N (move_base Hausdorff > epsilon) of the
  training split, bundled with a classifier (the one named, else the dataset's newest, else
  one trained now) into one checkpoint that the ``hybrid`` planner loads.

Runs on the CPU are reproducible: the same data, config and seed give bit-identical weights
whatever the machine's core count or ``OMP_NUM_THREADS``. Init and shuffling are seeded, torch
runs its deterministic algorithms, and training uses exactly ``num_threads`` torch threads (the
thread count changes how CPU kernels split their sums, hence the rounding, hence the weights;
training on the machine's default thread count made two demo runs disagree). On CUDA the
deterministic algorithms are asked for but not enforced. Runs are early-stopped on
validation loss and resumable: the checkpoint file is rewritten after every epoch and a rerun
with the same name and config continues from it. A finished checkpoint is identified by its
content hash (server.learn.checkpoints.content_hash).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import torch
from sqlalchemy.engine import Engine
from sqlmodel import Session, col, select
from torch import nn

import server
from server.data.queries import dataset_id
from server.db.models import Bag, Checkpoint, LearningSplit, PlannerConfig, Score
from server.db.models import Scenario as ScenarioRow
from server.learn.bev import BEVConfig
from server.learn.cache import LearningCache, build_cache
from server.learn.checkpoints import (
    CHECKPOINT_FORMAT,
    CheckpointError,
    checkpoint_path,
    content_hash,
    find_checkpoint,
    load_checkpoint,
    net_payload,
    read_file,
    register,
    save_file,
)
from server.learn.metrics import (
    binary_metrics,
    hausdorff_summary,
    waypoint_hausdorff,
)
from server.learn.models import ModelSpec, make_net, model_source_hash
from server.learn.splits import get_or_create_split

Kind = Literal["bc", "classifier", "hybrid"]
KINDS = ("bc", "classifier", "hybrid")


class TrainError(ValueError):
    """A training request that cannot run (the message says what to do)."""


@dataclass(frozen=True)
class TrainConfig:
    """Training parameters. ``device`` does not enter the config hash."""

    epochs: int = 30  # upper bound; early stopping usually ends sooner
    batch_size: int = 64
    lr: float = 1e-3  # Adam learning rate
    weight_decay: float = 1e-4  # AdamW decoupled weight decay
    patience: int = 5  # epochs without a better validation loss before stopping
    seed: int = 0  # weight init and shuffling
    width: int = 32  # network width (see ModelSpec)
    loss: Literal["l2", "soft_hausdorff"] = "l2"  # BC loss on waypoints
    soft_hausdorff_tau_m: float = 0.25  # m, temperature of the soft max/min
    epsilon_m: float = 1.0  # m, compliance threshold on the move_base Hausdorff
    label_planner_config_id: int | None = None  # move_base config for labels (None: newest)
    classifier_checkpoint: str = ""  # hybrid: classifier to bundle ("" : newest, else train)
    ood_dataset: str = ""  # extra out-of-distribution dataset for metrics ("" : none)
    split_seed: int = 0  # seed of the by-bag split (used when the split is first created)
    bev: BEVConfig = field(default_factory=BEVConfig)
    device: str = ""  # "" : cuda when available, else cpu
    # torch CPU threads while training, fixed (not the machine's count) so that weights do not
    # depend on the machine; part of the config hash, since another count gives other weights.
    num_threads: int = 1

    def __post_init__(self) -> None:
        if self.epochs < 1 or self.batch_size < 1 or self.patience < 1 or self.width < 4:
            raise ValueError("epochs, batch_size, patience must be >= 1 and width >= 4")
        if self.num_threads < 1:
            msg = f"num_threads must be >= 1 (got {self.num_threads}); it fixes the weights"
            raise ValueError(msg)
        if self.loss not in ("l2", "soft_hausdorff"):
            raise ValueError(f"loss must be 'l2' or 'soft_hausdorff', not {self.loss!r}")

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> TrainConfig:
        d = dict(d)
        d["bev"] = BEVConfig(**d.get("bev", {}))
        return cls(**d)


def config_hash(kind: str, config: TrainConfig) -> str:
    """Hash of what determines a trained model (kind + config, less device)."""
    d = config.to_dict()
    d.pop("device")
    return hashlib.sha256(json.dumps({"kind": kind, **d}, sort_keys=True).encode()).hexdigest()


@dataclass(frozen=True)
class TrainEvent:
    """What a progress callback sees: cache building, each batch and each finished epoch."""

    stage: Literal["cache", "batch", "epoch", "done"]
    kind: str
    epoch: int = 0  # 1-based epoch in progress / finished
    n_epochs: int = 0
    batch: int = 0
    n_batches: int = 0
    loss: float | None = None  # batch loss, or the epoch's mean training loss
    val_loss: float | None = None
    done: int = 0  # cache: scenarios done / total
    total: int = 0


ProgressFn = Callable[[TrainEvent], None]


# ---------------------------------------------------------------- labels from stored scores


def move_base_scores(
    engine: Engine, dataset: str, planner_config_id: int | None = None
) -> tuple[dict[int, float], int]:
    """Stored move_base Hausdorff per scenario of ``dataset`` and the config id they come from.

    With several move_base configs scored on the dataset, ``planner_config_id`` picks one,
    else the newest is used.
    """
    with Session(engine) as session:
        ds_id = dataset_id(session, dataset)
        scenario_ids = select(ScenarioRow.id).join(Bag).where(Bag.dataset_id == ds_id)
        configs = session.exec(
            select(PlannerConfig)
            .where(
                PlannerConfig.planner == "move_base",
                col(PlannerConfig.id).in_(
                    select(Score.planner_config_id).where(col(Score.scenario_id).in_(scenario_ids))
                ),
            )
            .order_by(col(PlannerConfig.created_at).desc(), col(PlannerConfig.id).desc())
        ).all()
        if not configs:
            msg = (
                f"dataset '{dataset}' has no move_base scores, which the labels come from; "
                f"run `sidewalk evaluate --dataset {dataset} --planners move_base` first"
            )
            raise TrainError(msg)
        if planner_config_id is None:
            chosen = configs[0]
        else:
            by_id = {c.id: c for c in configs}
            if planner_config_id not in by_id:
                have = ", ".join(str(c.id) for c in configs)
                msg = (
                    f"planner config {planner_config_id} is not a move_base config scored on "
                    f"'{dataset}' (move_base configs with scores: {have})"
                )
                raise TrainError(msg)
            chosen = by_id[planner_config_id]
        assert chosen.id is not None
        rows = session.exec(
            select(Score.scenario_id, Score.hausdorff).where(
                Score.planner_config_id == chosen.id, col(Score.scenario_id).in_(scenario_ids)
            )
        ).all()
    return {int(s): float(h) for s, h in rows}, int(chosen.id)


def compliance_labels(
    cache: LearningCache, scores: dict[int, float], epsilon_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per cache row: label c_t (1 = move_base compliant, -1 = no score) and the Hausdorff."""
    h = np.array([scores.get(int(s), math.nan) for s in cache.scenario_ids], dtype=np.float64)
    labels = np.where(np.isnan(h), -1, (h <= epsilon_m).astype(np.int64))
    return labels.astype(np.int64), h


# ---------------------------------------------------------------- batches and losses


@dataclass
class _Timer:
    data_s: float = 0.0


def _batches(
    cache: LearningCache,
    rows: np.ndarray,
    batch_size: int,
    device: torch.device,
    timer: _Timer,
    rng: np.random.Generator | None = None,
) -> Iterator[tuple[np.ndarray, torch.Tensor, torch.Tensor, torch.Tensor]]:
    """(rows, bev, state, target) batches; rows sorted inside a batch for memmap locality."""
    order = rows if rng is None else rows[rng.permutation(rows.size)]
    for b0 in range(0, order.size, batch_size):
        t0 = time.perf_counter()
        idx = np.sort(order[b0 : b0 + batch_size])
        bev = torch.from_numpy(np.ascontiguousarray(cache.bev[idx])).to(device)
        state = torch.from_numpy(np.ascontiguousarray(cache.state[idx])).to(device)
        target = torch.from_numpy(np.ascontiguousarray(cache.target[idx])).to(device)
        timer.data_s += time.perf_counter() - t0
        yield idx, bev, state, target


def _with_origin(w: torch.Tensor) -> torch.Tensor:
    return torch.cat([torch.zeros_like(w[:, :1]), w], dim=1)


def soft_hausdorff(pred: torch.Tensor, target: torch.Tensor, tau_m: float) -> torch.Tensor:
    """Differentiable Hausdorff of (B, K, 2) waypoint sets (both with the origin), per sample.

    max and min are replaced by tau-scaled log-sum-exp; as tau -> 0 it becomes the Hausdorff
    distance (it overestimates by at most tau * log(K + 1)).
    """
    a, b = _with_origin(pred), _with_origin(target)
    d = torch.cdist(a, b)  # (B, K+1, K+1)
    a_to_b = -tau_m * torch.logsumexp(-d / tau_m, dim=2)  # soft nearest distance of each a
    b_to_a = -tau_m * torch.logsumexp(-d / tau_m, dim=1)
    directed = tau_m * torch.logsumexp(torch.stack([a_to_b, b_to_a], dim=1) / tau_m, dim=2)
    return tau_m * torch.logsumexp(directed / tau_m, dim=1)


def _bc_loss(config: TrainConfig) -> Callable[[torch.Tensor, torch.Tensor], torch.Tensor]:
    if config.loss == "soft_hausdorff":
        return lambda p, t: soft_hausdorff(p, t, config.soft_hausdorff_tau_m).mean()
    return lambda p, t: ((p - t) ** 2).sum(dim=-1).mean()


@contextmanager
def _deterministic(num_threads: int, device: torch.device) -> Iterator[None]:
    """For the duration of a run: deterministic torch algorithms (enforced on the CPU; CUDA's
    cuBLAS would also need CUBLAS_WORKSPACE_CONFIG set before it starts), exactly
    ``num_threads`` CPU threads, and the caller's random state kept as it was."""
    was, was_warn = (
        torch.are_deterministic_algorithms_enabled(),
        torch.is_deterministic_algorithms_warn_only_enabled(),
    )
    threads = torch.get_num_threads()
    torch.use_deterministic_algorithms(True, warn_only=device.type != "cpu")
    torch.set_num_threads(num_threads)
    try:
        with torch.random.fork_rng(devices=[]):
            yield
    finally:
        torch.use_deterministic_algorithms(was, warn_only=was_warn)
        torch.set_num_threads(threads)


def _device(config: TrainConfig) -> torch.device:
    if config.device:
        return torch.device(config.device)
    return torch.device("cuda" if torch.cuda.is_available() else "cpu")


@torch.no_grad()
def predict(
    net: nn.Module, cache: LearningCache, rows: np.ndarray, batch_size: int = 256
) -> np.ndarray:
    """Network outputs for cache rows, in the order of ``rows`` (numpy, float32)."""
    device = next(net.parameters()).device
    net.eval()
    outs: list[np.ndarray] = []
    order = np.argsort(rows, kind="stable")
    for _, bev, state, _t in _batches(cache, rows[order], batch_size, device, _Timer()):
        outs.append(net(bev, state).float().cpu().numpy())
    if not outs:
        return np.zeros((0,), dtype=np.float32)
    out = np.concatenate(outs)
    result = np.empty_like(out)
    result[order] = out
    return result


def p_compliant(net: nn.Module, cache: LearningCache, rows: np.ndarray) -> np.ndarray:
    """Classifier probability of class 1 (move_base compliant) per row."""
    logits = predict(net, cache, rows)
    if logits.size == 0:
        return np.zeros(0)
    return torch.softmax(torch.from_numpy(logits), dim=1)[:, 1].numpy()


# ---------------------------------------------------------------- the generic fit loop


@dataclass
class _Job:
    """One network's training problem."""

    kind: str  # "bc" | "classifier"
    role: str  # "bc" | "classifier" (name inside the checkpoint)
    cache: LearningCache
    train_rows: np.ndarray
    val_rows: np.ndarray
    labels: np.ndarray | None = None  # per cache row (classifier)
    class_weights: torch.Tensor | None = None


def _loss_fn(
    job: _Job, config: TrainConfig, device: torch.device
) -> Callable[[nn.Module, np.ndarray, torch.Tensor, torch.Tensor, torch.Tensor], torch.Tensor]:
    if job.kind == "bc":
        bc = _bc_loss(config)
        return lambda net, _idx, bev, state, target: bc(net(bev, state), target)
    assert job.labels is not None and job.class_weights is not None
    labels = torch.from_numpy(job.labels)
    ce = nn.CrossEntropyLoss(weight=job.class_weights.to(device))
    return lambda net, idx, bev, state, _t: ce(net(bev, state), labels[idx].to(device))


def _fit(
    job: _Job,
    config: TrainConfig,
    *,
    path: Path,
    base_meta: dict[str, Any],
    extra_nets: dict[str, dict[str, Any]],
    progress: ProgressFn | None,
    resume_state: dict[str, Any] | None,
) -> tuple[nn.Module, list[dict[str, Any]]]:
    """Train one network with early stopping; rewrite ``path`` after every epoch."""
    device = _device(config)
    torch.manual_seed(config.seed)
    bev_cfg = job.cache.config
    spec = ModelSpec(
        in_channels=bev_cfg.shape[0],
        state_dim=bev_cfg.state_dim,
        n_waypoints=bev_cfg.n_waypoints,
        width=config.width,
    )
    net = make_net(job.kind, spec).to(device)
    opt = torch.optim.AdamW(net.parameters(), lr=config.lr, weight_decay=config.weight_decay)
    history: list[dict[str, Any]] = []
    best_val, best_state, bad_epochs, start = math.inf, None, 0, 0
    if resume_state is not None:
        net.load_state_dict(resume_state["state_dict"])
        opt.load_state_dict(resume_state["optimizer"])
        history = list(resume_state["history"])
        best_val, bad_epochs = float(resume_state["best_val"]), int(resume_state["bad_epochs"])
        best_state, start = resume_state["best_state"], int(resume_state["epoch"])
    loss_fn = _loss_fn(job, config, device)
    n_batches = math.ceil(job.train_rows.size / config.batch_size)
    # With no validation rows (e.g. no non-compliant scenario in the val bags) early stopping
    # falls back to the training loss.
    for epoch in range(start, config.epochs):
        if bad_epochs >= config.patience:
            break
        t0 = time.perf_counter()
        timer = _Timer()
        rng = np.random.default_rng([config.seed, epoch])
        net.train()
        total, count = 0.0, 0
        for b, (idx, bev, state, target) in enumerate(
            _batches(job.cache, job.train_rows, config.batch_size, device, timer, rng)
        ):
            opt.zero_grad(set_to_none=True)
            loss = loss_fn(net, idx, bev, state, target)
            loss.backward()
            opt.step()
            loss_value = float(loss.detach())
            total += loss_value * idx.size
            count += idx.size
            if progress is not None:
                progress(
                    TrainEvent(
                        "batch", job.role, epoch + 1, config.epochs, b + 1, n_batches, loss_value
                    )
                )
        train_loss = total / max(count, 1)
        val_loss = _eval_loss(net, job, loss_fn, device, timer)
        score = val_loss if val_loss is not None else train_loss
        if score < best_val - 1e-9:
            best_val, bad_epochs = score, 0
            best_state = {k: v.detach().cpu().clone() for k, v in net.state_dict().items()}
        else:
            bad_epochs += 1
        history.append(
            {
                "epoch": epoch + 1,
                "train_loss": train_loss,
                "val_loss": val_loss,
                "epoch_s": time.perf_counter() - t0,
                "data_s": timer.data_s,
            }
        )
        state_dict = {k: v.detach().cpu() for k, v in net.state_dict().items()}
        _save_progress(
            path,
            base_meta,
            extra_nets,
            job,
            spec,
            state_dict,
            {
                "role": job.role,
                "epoch": epoch + 1,
                "state_dict": state_dict,
                "optimizer": opt.state_dict(),
                "history": history,
                "best_val": best_val,
                "best_state": best_state,
                "bad_epochs": bad_epochs,
            },
        )
        if progress is not None:
            progress(
                TrainEvent(
                    "epoch",
                    job.role,
                    epoch + 1,
                    config.epochs,
                    n_batches,
                    n_batches,
                    train_loss,
                    val_loss,
                )
            )
    if best_state is not None:
        net.load_state_dict(best_state)
    return net.eval(), history


@torch.no_grad()
def _eval_loss(
    net: nn.Module,
    job: _Job,
    loss_fn: Callable[..., torch.Tensor],
    device: torch.device,
    timer: _Timer,
) -> float | None:
    if job.val_rows.size == 0:
        return None
    net.eval()
    total = 0.0
    for idx, bev, state, target in _batches(job.cache, job.val_rows, 256, device, timer):
        total += float(loss_fn(net, idx, bev, state, target)) * idx.size
    return total / job.val_rows.size


def _save_progress(
    path: Path,
    base_meta: dict[str, Any],
    extra_nets: dict[str, dict[str, Any]],
    job: _Job,
    spec: ModelSpec,
    state_dict: dict[str, torch.Tensor],
    train_state: dict[str, Any],
) -> None:
    nets = dict(extra_nets)
    nets[job.role] = {
        "kind": job.kind,
        "spec": spec.to_dict(),
        "state_dict": state_dict,
        "bev": job.cache.config.to_dict(),
    }
    save_file(
        {
            "format": CHECKPOINT_FORMAT,
            "kind": base_meta["kind"],
            "nets": nets,
            "meta": base_meta,
            "finished": False,
            "train_state": train_state,
        },
        path,
    )


# ---------------------------------------------------------------- the public entry point


def default_name(kind: str, dataset: str, config: TrainConfig) -> str:
    """``<kind>-<dataset>-<config hash[:8]>``."""
    return f"{kind}-{dataset}-{config_hash(kind, config)[:8]}"


def train_model(
    kind: Kind,
    *,
    engine: Engine,
    home: Path,
    dataset: str,
    name: str | None = None,
    config: TrainConfig = TrainConfig(),  # frozen, so a shared default is safe
    split: str = "default",
    progress: ProgressFn | None = None,
    resume: bool = True,
) -> Checkpoint:
    """Train (or resume, or return the finished) ``kind`` model on ``dataset``'s train split.

    Returns the registered ``Checkpoint`` row; the file is ``home / row.path``.
    """
    if kind not in KINDS:
        raise TrainError(f"unknown model kind '{kind}' (kinds: {', '.join(KINDS)})")
    name = name or default_name(kind, dataset, config)
    path = checkpoint_path(home, name)
    c_hash = config_hash(kind, config)
    resume_state: dict[str, Any] | None = None
    if path.is_file():
        payload = read_file(path)
        same = payload["meta"].get("config_hash") == c_hash and payload["kind"] == kind
        if resume and not same:
            msg = (
                f"checkpoint '{name}' exists with another kind or config; pick another name "
                "or pass resume=False to overwrite it"
            )
            raise TrainError(msg)
        if resume and payload.get("finished"):
            return _register_payload(engine, home, name, path, payload)
        if resume:
            resume_state = payload.get("train_state")
    split_row = get_or_create_split(engine, dataset, name=split, seed=config.split_seed)
    with Session(engine) as session:
        ds_id = dataset_id(session, dataset)
    cache = build_cache(engine, home, dataset, config.bev, progress=_cache_progress(progress, kind))
    train_rows = cache.rows_of_bags(split_row.bags["train"])
    val_rows = cache.rows_of_bags(split_row.bags["val"])
    test_rows = cache.rows_of_bags(split_row.bags["test"])
    if train_rows.size == 0:
        raise TrainError(f"the train bags of split '{split}' of '{dataset}' have no scenarios")
    base_meta: dict[str, Any] = {
        "kind": kind,
        "name": name,
        "dataset": dataset,
        "dataset_id": ds_id,
        "split": {
            "id": split_row.id,
            "name": split_row.name,
            "seed": split_row.seed,
            "bags": split_row.bags,
        },
        "config": config.to_dict(),
        "config_hash": c_hash,
        "bev": config.bev.to_dict(),
        "code_version": server.__version__,
        "model_hash": model_source_hash(),
        "cache": cache.folder.name,
    }
    with _deterministic(config.num_threads, _device(config)):
        if kind == "bc":
            job = _Job("bc", "bc", cache, train_rows, val_rows)
            net, history = _fit(
                job,
                config,
                path=path,
                base_meta=base_meta,
                extra_nets={},
                progress=progress,
                resume_state=resume_state,
            )
            metrics = _bc_metrics(net, cache, {"val": val_rows, "test": test_rows}, config)
            metrics.update(_ood_bc_metrics(engine, home, net, config))
            nets = {"bc": net}
        else:
            trainer = _train_classifier if kind == "classifier" else _train_hybrid
            trained, history, metrics, extra = trainer(
                engine,
                home,
                dataset,
                cache,
                split_row,
                config,
                path,
                base_meta,
                progress,
                resume_state,
            )
            base_meta.update(extra)
            nets = {"classifier": trained} if isinstance(trained, nn.Module) else trained
    meta = {
        **base_meta,
        "metrics": metrics,
        "history": history,
        "n_scenarios": {
            "train": int(train_rows.size),
            "val": int(val_rows.size),
            "test": int(test_rows.size),
        },
    }
    payload = {
        "format": CHECKPOINT_FORMAT,
        "kind": kind,
        "nets": {
            role: {**net_payload(_net_kind(role), n.cpu()), "bev": config.bev.to_dict()}
            for role, n in nets.items()
        },
        "meta": meta,
        "finished": True,
    }
    if kind == "hybrid":  # the classifier keeps the BEV config it was trained with
        payload["nets"]["classifier"]["bev"] = base_meta["classifier_bev"]
    meta["content_hash"] = content_hash(payload)
    save_file(payload, path)
    row = _register_payload(engine, home, name, path, payload)
    if progress is not None:
        progress(TrainEvent("done", kind, len(history), config.epochs))
    return row


def _net_kind(role: str) -> str:
    return "classifier" if role == "classifier" else "bc"


def _cache_progress(progress: ProgressFn | None, kind: str) -> Callable[[int, int], None] | None:
    if progress is None:
        return None
    return lambda done, total: progress(TrainEvent("cache", kind, done=done, total=total))


def _register_payload(
    engine: Engine, home: Path, name: str, path: Path, payload: dict[str, Any]
) -> Checkpoint:
    meta = payload["meta"]
    return register(
        engine,
        name=name,
        kind=payload["kind"],
        dataset_id=int(meta["dataset_id"]),
        split_id=meta["split"]["id"],
        path_rel=str(path.relative_to(home)),
        config=meta["config"],
        metrics=meta.get("metrics", {}),
        code_version=f"{meta['code_version']}+{meta['model_hash']}",
        content_hash=meta.get("content_hash") or content_hash(payload),
    )


def _resume_for(resume_state: dict[str, Any] | None, role: str) -> dict[str, Any] | None:
    return resume_state if resume_state is not None and resume_state.get("role") == role else None


# ---------------------------------------------------------------- per-kind details


def _bc_metrics(
    net: nn.Module, cache: LearningCache, parts: dict[str, np.ndarray], config: TrainConfig
) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for part, rows in parts.items():
        pred = predict(net, cache, rows)
        h = waypoint_hausdorff(pred, np.asarray(cache.target[rows])) if rows.size else np.zeros(0)
        out[part] = hausdorff_summary(h, config.epsilon_m)
    return out


def _ood_cache(engine: Engine, home: Path, config: TrainConfig) -> LearningCache | None:
    if not config.ood_dataset:
        return None
    return build_cache(engine, home, config.ood_dataset, config.bev)


def _ood_bc_metrics(
    engine: Engine, home: Path, net: nn.Module, config: TrainConfig
) -> dict[str, Any]:
    cache = _ood_cache(engine, home, config)
    if cache is None:
        return {}
    rows = np.arange(len(cache))
    return {
        "ood": {
            "dataset": config.ood_dataset,
            **_bc_metrics(net, cache, {"all": rows}, config)["all"],
        }
    }


def _classifier_job(
    engine: Engine,
    dataset: str,
    cache: LearningCache,
    split_row: LearningSplit,
    config: TrainConfig,
) -> tuple[_Job, np.ndarray, np.ndarray, int]:
    scores, pc_id = move_base_scores(engine, dataset, config.label_planner_config_id)
    labels, h = compliance_labels(cache, scores, config.epsilon_m)

    def labelled(bags: list[int]) -> np.ndarray:
        rows = cache.rows_of_bags(bags)
        return rows[labels[rows] >= 0]

    train_rows, val_rows = labelled(split_row.bags["train"]), labelled(split_row.bags["val"])
    if train_rows.size == 0:
        raise TrainError(
            f"no training scenario of '{dataset}' has a move_base score; run "
            f"`sidewalk evaluate --dataset {dataset} --planners move_base` first"
        )
    counts = np.bincount(labels[train_rows], minlength=2).astype(np.float64)
    # Balanced weights n / (2 n_c); an absent class keeps weight 1 (nothing to balance).
    weights = np.where(counts > 0, counts.sum() / (2.0 * np.maximum(counts, 1.0)), 1.0)
    job = _Job(
        "classifier",
        "classifier",
        cache,
        train_rows,
        val_rows,
        labels,
        torch.tensor(weights, dtype=torch.float32),
    )
    return job, labels, h, pc_id


def _classifier_metrics(
    net: nn.Module, cache: LearningCache, labels: np.ndarray, bags: dict[str, list[int]]
) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for part, b in bags.items():
        rows = cache.rows_of_bags(b)
        rows = rows[labels[rows] >= 0]
        out[part] = binary_metrics(labels[rows], p_compliant(net, cache, rows))
    return out


def _train_classifier(
    engine: Engine,
    home: Path,
    dataset: str,
    cache: LearningCache,
    split_row: LearningSplit,
    config: TrainConfig,
    path: Path,
    base_meta: dict[str, Any],
    progress: ProgressFn | None,
    resume_state: dict[str, Any] | None,
) -> tuple[nn.Module, list[dict[str, Any]], dict[str, Any], dict[str, Any]]:
    job, labels, _h, pc_id = _classifier_job(engine, dataset, cache, split_row, config)
    extra = {
        "label_planner_config_id": pc_id,
        "epsilon_m": config.epsilon_m,
        "class_counts_train": np.bincount(labels[job.train_rows], minlength=2).tolist(),
    }
    net, history = _fit(
        job,
        config,
        path=path,
        base_meta={**base_meta, **extra},
        extra_nets={},
        progress=progress,
        resume_state=_resume_for(resume_state, "classifier"),
    )
    metrics = _classifier_metrics(
        net, cache, labels, {p: split_row.bags[p] for p in ("train", "val", "test")}
    )
    ood = _ood_cache(engine, home, config)
    if ood is not None:
        try:
            scores, _ = move_base_scores(engine, config.ood_dataset)
        except TrainError as exc:
            metrics["ood"] = {"dataset": config.ood_dataset, "error": str(exc)}
        else:
            ood_labels, _ = compliance_labels(ood, scores, config.epsilon_m)
            rows = np.flatnonzero(ood_labels >= 0)
            metrics["ood"] = {
                "dataset": config.ood_dataset,
                **binary_metrics(ood_labels[rows], p_compliant(net, ood, rows)),
            }
    return net, history, metrics, extra


def _newest_classifier(engine: Engine, ds_id: int) -> Checkpoint | None:
    with Session(engine) as session:
        row = session.exec(
            select(Checkpoint)
            .where(Checkpoint.kind == "classifier", Checkpoint.dataset_id == ds_id)
            .order_by(col(Checkpoint.created_at).desc(), col(Checkpoint.id).desc())
        ).first()
        if row is not None:
            session.expunge(row)
    return row


def _train_hybrid(
    engine: Engine,
    home: Path,
    dataset: str,
    cache: LearningCache,
    split_row: LearningSplit,
    config: TrainConfig,
    path: Path,
    base_meta: dict[str, Any],
    progress: ProgressFn | None,
    resume_state: dict[str, Any] | None,
) -> tuple[dict[str, nn.Module], list[dict[str, Any]], dict[str, Any], dict[str, Any]]:
    ds_id = int(base_meta["dataset_id"])
    if config.classifier_checkpoint:
        clf_row = find_checkpoint(engine, config.classifier_checkpoint, kind="classifier")
    else:
        clf_row = _newest_classifier(engine, ds_id)
        if clf_row is None:
            clf_row = train_model(
                "classifier",
                engine=engine,
                home=home,
                dataset=dataset,
                config=config,
                split=split_row.name,
                progress=progress,
            )
    try:
        clf = load_checkpoint(engine, home, clf_row.name)
    except CheckpointError as exc:
        raise TrainError(f"hybrid: cannot use classifier '{clf_row.name}': {exc}") from exc
    classifier = clf.models["classifier"]
    # D^N: the training scenarios where stored move_base is NOT compliant.
    scores, pc_id = move_base_scores(engine, dataset, config.label_planner_config_id)
    labels, h_mb = compliance_labels(cache, scores, config.epsilon_m)

    def non_compliant(bags: list[int]) -> np.ndarray:
        rows = cache.rows_of_bags(bags)
        return rows[labels[rows] == 0]

    train_rows = non_compliant(split_row.bags["train"])
    val_rows = non_compliant(split_row.bags["val"])
    if train_rows.size == 0:
        msg = (
            f"hybrid: no training scenario of '{dataset}' is non-compliant for move_base "
            f"(Hausdorff > {config.epsilon_m} m), so there is nothing to train the BC on"
        )
        raise TrainError(msg)
    extra = {
        "label_planner_config_id": pc_id,
        "epsilon_m": config.epsilon_m,
        "classifier_checkpoint": clf.name,
        "classifier_bev": clf.meta["bev"],
        "n_non_compliant": {"train": int(train_rows.size), "val": int(val_rows.size)},
    }
    clf_item = {**net_payload("classifier", classifier), "bev": clf.meta["bev"]}
    job = _Job("bc", "bc", cache, train_rows, val_rows)
    bc, history = _fit(
        job,
        config,
        path=path,
        base_meta={**base_meta, **extra},
        extra_nets={"classifier": clf_item},
        progress=progress,
        resume_state=_resume_for(resume_state, "bc"),
    )
    metrics = _hybrid_metrics(
        engine, home, bc, classifier, clf.meta["bev"], cache, labels, h_mb, split_row, config
    )
    return {"bc": bc, "classifier": classifier}, history, metrics, extra


def _hybrid_metrics(
    engine: Engine,
    home: Path,
    bc: nn.Module,
    classifier: nn.Module,
    clf_bev: dict[str, Any],
    cache: LearningCache,
    labels: np.ndarray,
    h_mb: np.ndarray,
    split_row: LearningSplit,
    config: TrainConfig,
) -> dict[str, Any]:
    """move_base vs D^N-BC vs hybrid (threshold 0.5) on the labelled val/test scenarios.

    move_base's Hausdorff is the stored score; the BC's is against the resampled
    demonstration (see waypoint_hausdorff).
    """
    clf_cache = (
        cache
        if BEVConfig(**clf_bev) == cache.config
        else build_cache(engine, home, cache.meta["dataset"], BEVConfig(**clf_bev))
    )
    out: dict[str, Any] = {}
    for part in ("val", "test"):
        rows = cache.rows_of_bags(split_row.bags[part])
        rows = rows[labels[rows] >= 0]
        if rows.size == 0:
            out[part] = {"n": 0}
            continue
        h_bc = waypoint_hausdorff(predict(bc, cache, rows), np.asarray(cache.target[rows]))
        clf_rows = clf_cache.rows_of_scenarios(cache.scenario_ids[rows])
        p = p_compliant(classifier, clf_cache, clf_rows)
        h_hybrid = np.where(p >= 0.5, h_mb[rows], h_bc)
        out[part] = {
            "move_base": hausdorff_summary(h_mb[rows], config.epsilon_m),
            "bc_dn": hausdorff_summary(h_bc, config.epsilon_m),
            "hybrid": hausdorff_summary(h_hybrid, config.epsilon_m),
            "pct_move_base": float(100.0 * (p >= 0.5).mean()),
        }
    return out
