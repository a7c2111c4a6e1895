"""Networks, losses and metrics without a database."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from server.eval.hausdorff import hausdorff
from server.learn.metrics import binary_metrics, roc_auc, waypoint_hausdorff
from server.learn.models import BCNet, ClassifierNet, ModelSpec
from server.learn.train import soft_hausdorff
from tests.learn.fixtures import one_thread  # noqa: F401 (pytest fixtures)

SPEC = ModelSpec(in_channels=5, state_dim=14, n_waypoints=8, width=8)


def inputs(b: int, seed: int = 0, n: int = 64) -> tuple[torch.Tensor, torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    bev = (torch.rand(b, 5, n, n, generator=g) > 0.97).to(torch.uint8) * 255
    state = torch.randn(b, 14, generator=g)
    state[:, :2] = torch.tensor([10.0, 0.0]) + torch.randn(b, 2, generator=g)
    return bev, state


def test_untrained_bc_is_the_straight_line_to_the_goal_in_the_robot_frame() -> None:
    torch.manual_seed(0)
    net = BCNet(SPEC).eval()
    bev, state = inputs(3)
    with torch.no_grad():
        out = net(bev, state)
    assert out.shape == (3, 8, 2)
    frac = torch.arange(1, 9) / 8
    torch.testing.assert_close(out, frac[None, :, None] * state[:, None, :2])
    torch.testing.assert_close(out[:, -1], state[:, :2])  # ends at the goal


def test_classifier_gives_two_logits_and_batch_one_equals_batched() -> None:
    torch.manual_seed(0)
    net = ClassifierNet(SPEC).eval()
    bev, state = inputs(4)
    with torch.no_grad():
        batched = net(bev, state)
        single = torch.cat([net(bev[i : i + 1], state[i : i + 1]) for i in range(4)])
    assert batched.shape == (4, 2)
    torch.testing.assert_close(single, batched, rtol=1e-5, atol=1e-5)  # GroupNorm, not batch


def test_bc_overfits_a_tiny_batch_of_curved_paths() -> None:
    torch.manual_seed(0)
    net = BCNet(SPEC)
    bev, state = inputs(8, seed=1, n=32)
    s = torch.linspace(1 / 8, 1, 8)
    bend = torch.linspace(-2, 2, 8)  # each sample swerves by a different amount
    target = torch.stack(
        [10 * s[None, :].expand(8, 8), bend[:, None] * torch.sin(torch.pi * s)], -1
    )
    opt = torch.optim.Adam(net.parameters(), lr=3e-3)
    first = None
    for _ in range(300):
        opt.zero_grad()
        loss = ((net(bev, state) - target) ** 2).sum(-1).mean()
        loss.backward()
        opt.step()
        first = float(loss.detach()) if first is None else first
    assert first > 0.5
    assert float(loss.detach()) < 0.05  # m^2 mean squared waypoint error


def test_soft_hausdorff_tends_to_the_hausdorff_distance() -> None:
    g = torch.Generator().manual_seed(2)
    a, b = torch.randn(5, 8, 2, generator=g), torch.randn(5, 8, 2, generator=g)
    exact = waypoint_hausdorff(a.numpy(), b.numpy())
    for i in range(5):  # the batch helper agrees with the reference implementation
        pa = np.vstack([[0, 0], a[i].numpy()])
        pb = np.vstack([[0, 0], b[i].numpy()])
        assert exact[i] == pytest.approx(hausdorff(pa, pb), abs=1e-6)
    soft = soft_hausdorff(a, b, tau_m=0.01).numpy()
    np.testing.assert_allclose(soft, exact, atol=0.05)
    a.requires_grad_(True)
    soft_hausdorff(a, b, tau_m=0.25).sum().backward()
    assert a.grad is not None and torch.isfinite(a.grad).all() and a.grad.abs().sum() > 0


def test_roc_auc_is_the_rank_statistic() -> None:
    assert roc_auc(np.array([0, 0, 1, 1]), np.array([0.1, 0.2, 0.8, 0.9])) == 1.0
    assert roc_auc(np.array([1, 1, 0, 0]), np.array([0.1, 0.2, 0.8, 0.9])) == 0.0
    assert roc_auc(np.array([0, 1, 0, 1]), np.full(4, 0.5)) == 0.5  # ties count one half
    assert roc_auc(np.ones(3), np.arange(3.0)) is None
    rng = np.random.default_rng(0)
    y = rng.integers(0, 2, 200)
    s = np.round(rng.random(200) + 0.3 * y, 1)  # rounded: many ties
    pos, neg = s[y == 1], s[y == 0]
    pairs = (pos[:, None] > neg[None, :]).mean() + 0.5 * (pos[:, None] == neg[None, :]).mean()
    assert roc_auc(y, s) == pytest.approx(pairs, abs=1e-12)


def test_binary_metrics_count_class_one_as_positive() -> None:
    m = binary_metrics(np.array([1, 1, 0, 0, 1]), np.array([0.9, 0.4, 0.6, 0.1, 0.7]))
    assert m["accuracy"] == pytest.approx(3 / 5)
    assert m["precision"] == pytest.approx(2 / 3)
    assert m["recall"] == pytest.approx(2 / 3)
    assert m["roc_auc"] == pytest.approx(5 / 6)
