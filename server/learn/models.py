"""Small networks for behaviour cloning and the move_base-compliance classifier.

Both share one design: a CNN over the BEV (strided 3x3/5x5 convolutions with GroupNorm,
then global average + max pooling: occupancy is sparse, so the max keeps thin obstacles
that the average would wash out) and an MLP over the state vector (goal + odometry), joined
by an MLP head. GroupNorm rather than BatchNorm: results do not depend on the batch size,
so batch-1 inference equals batched inference and tiny training batches are stable.

``BCNet`` predicts K waypoints as **residuals around the straight line to the goal**
(waypoint k = (k/K) * goal + residual_k): a zero output is already a sensible plan that
ends at the goal, and the network only has to learn the deviations that humans make.
``ClassifierNet`` returns 2 logits; class 1 means "move_base is compliant here" (c_t = 1).
"""

from __future__ import annotations

import hashlib
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

STATE_SCALE = 0.1  # metres and m/s -> roughly unit range (goals lie ~10 m away)


@dataclass(frozen=True)
class ModelSpec:
    """Everything needed to rebuild a network before loading its weights."""

    in_channels: int = 5  # BEV channels
    state_dim: int = 14  # goal (2) + 3 per odometry sample
    n_waypoints: int = 16  # K (BCNet only)
    width: int = 32  # channels of the widest conv layer (the others are fractions of it)

    def to_dict(self) -> dict[str, int]:
        return asdict(self)


def _norm(c: int) -> nn.GroupNorm:
    return nn.GroupNorm(min(8, c // 2) or 1, c)


class Encoder(nn.Module):
    """BEV (uint8 or float in 0..255) + state -> feature vector of ``2 * width + width``."""

    def __init__(self, spec: ModelSpec) -> None:
        super().__init__()
        w = spec.width
        c1, c2 = max(4, w // 4), max(4, w // 2)
        self.conv = nn.Sequential(
            nn.Conv2d(spec.in_channels, c1, 5, stride=2, padding=2),
            _norm(c1),
            nn.ReLU(inplace=True),
            nn.Conv2d(c1, c2, 3, stride=2, padding=1),
            _norm(c2),
            nn.ReLU(inplace=True),
            nn.Conv2d(c2, w, 3, stride=2, padding=1),
            _norm(w),
            nn.ReLU(inplace=True),
            nn.Conv2d(w, w, 3, stride=2, padding=1),
            _norm(w),
            nn.ReLU(inplace=True),
        )
        self.state_mlp = nn.Sequential(
            nn.Linear(spec.state_dim, w), nn.ReLU(inplace=True), nn.Linear(w, w)
        )
        self.out_dim = 3 * w

    def forward(self, bev: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        x = self.conv(bev.float() * (1.0 / 255.0))
        pooled = torch.cat([x.mean(dim=(2, 3)), x.amax(dim=(2, 3))], dim=1)
        return torch.cat([pooled, self.state_mlp(state * STATE_SCALE)], dim=1)


class BCNet(nn.Module):
    """Behaviour cloning: (B, C, NX, NY) BEV + (B, D) state -> (B, K, 2) waypoints (robot frame,
    m). ``state[:, :2]`` must be the goal in metres (see server.learn.bev.scenario_state)."""

    line_frac: torch.Tensor  # (K,) buffer k / K: the straight line's waypoints as goal fractions

    def __init__(self, spec: ModelSpec) -> None:
        super().__init__()
        self.spec = spec
        self.encoder = Encoder(spec)
        self.head = nn.Sequential(
            nn.Linear(self.encoder.out_dim, 4 * spec.width),
            nn.ReLU(inplace=True),
            nn.Linear(4 * spec.width, 2 * spec.n_waypoints),
        )
        # Start from the straight line exactly: the residual head begins at zero.
        last = self.head[-1]
        assert isinstance(last, nn.Linear)
        nn.init.zeros_(last.weight)
        nn.init.zeros_(last.bias)
        frac = torch.arange(1, spec.n_waypoints + 1, dtype=torch.float32) / spec.n_waypoints
        self.register_buffer("line_frac", frac, persistent=False)

    def forward(self, bev: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        k = self.spec.n_waypoints
        residual = self.head(self.encoder(bev, state)).view(-1, k, 2)
        line = self.line_frac[None, :, None] * state[:, None, :2]
        return line + residual


class ClassifierNet(nn.Module):
    """(B, C, NX, NY) BEV + (B, D) state -> (B, 2) logits; class 1 = move_base compliant."""

    def __init__(self, spec: ModelSpec) -> None:
        super().__init__()
        self.spec = spec
        self.encoder = Encoder(spec)
        self.head = nn.Sequential(
            nn.Linear(self.encoder.out_dim, 2 * spec.width),
            nn.ReLU(inplace=True),
            nn.Linear(2 * spec.width, 2),
        )

    def forward(self, bev: torch.Tensor, state: torch.Tensor) -> torch.Tensor:
        return self.head(self.encoder(bev, state))


NETS: dict[str, type[nn.Module]] = {"bc": BCNet, "classifier": ClassifierNet}


def make_net(kind: str, spec: ModelSpec | dict[str, Any]) -> nn.Module:
    """A fresh network of ``kind`` ("bc" | "classifier")."""
    if kind not in NETS:
        raise ValueError(f"unknown network kind '{kind}' (kinds: {', '.join(NETS)})")
    return NETS[kind](spec if isinstance(spec, ModelSpec) else ModelSpec(**spec))


def model_source_hash() -> str:
    """Hash of this file: checkpoints record which network code produced them (no git)."""
    return hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16]
