"""Joystick encoding of the demonstrator's commands, invertible so readers recover (v, ω).

Jackal (``/bluetooth_teleop/joy``, teleop_twist_joy style, 8 axes, 12 buttons):
    axes[1] = v / 2.0 m/s (forward positive), axes[0] = ω / 1.4 rad/s (left turn positive);
    buttons[0] = 1 is the dead-man button, held while driving (always held here).
    Decode: v = 2.0 · axes[1], ω = 1.4 · axes[0].

Spot (``/joystick``, UT-AMRL spot_autonomy PS4 mapping, 8 axes, 12 buttons):
    axes[4] = forward, axes[3] = lateral, axes[0] = rotation, each decoded by the robot as
    ``((a − sign(a)·0.02) / (1 − 0.02)) · scale`` with scale −1.6 m/s (linear) and −90 °/s
    (angular). ``encode`` inverts exactly that: ``a = sign(u)·(|u|·0.98 + 0.02)`` with
    ``u = value / scale``; zero stays zero. No buttons are pressed (mode switching not modelled).

All values are clipped to the joystick range [-1, 1].
"""

from __future__ import annotations

import numpy as np

N_AXES = 8
N_BUTTONS = 12

JACKAL_V_SCALE_MPS = 2.0
JACKAL_W_SCALE_RADPS = 1.4
SPOT_DEADZONE = 0.02
SPOT_LINEAR_SCALE_MPS = -1.6
SPOT_ANGULAR_SCALE_RADPS = -np.deg2rad(90.0)


def _spot_axis(value: float, scale: float) -> float:
    u = value / scale
    if u == 0.0:
        return 0.0
    return float(np.clip(np.sign(u) * (abs(u) * (1 - SPOT_DEADZONE) + SPOT_DEADZONE), -1, 1))


def _spot_value(axis: float, scale: float) -> float:
    if axis == 0.0:
        return 0.0
    return (axis - np.sign(axis) * SPOT_DEADZONE) / (1 - SPOT_DEADZONE) * scale


def encode(
    robot: str, v_mps: float, vy_mps: float, w_radps: float
) -> tuple[list[float], list[int]]:
    """Axes and buttons for a commanded base_link velocity."""
    axes = [0.0] * N_AXES
    buttons = [0] * N_BUTTONS
    if robot == "jackal":
        axes[1] = float(np.clip(v_mps / JACKAL_V_SCALE_MPS, -1, 1))
        axes[0] = float(np.clip(w_radps / JACKAL_W_SCALE_RADPS, -1, 1))
        buttons[0] = 1
    else:
        axes[4] = _spot_axis(v_mps, SPOT_LINEAR_SCALE_MPS)
        axes[3] = _spot_axis(vy_mps, SPOT_LINEAR_SCALE_MPS)
        axes[0] = _spot_axis(w_radps, SPOT_ANGULAR_SCALE_RADPS)
    return axes, buttons


def decode(robot: str, axes: list[float] | np.ndarray) -> tuple[float, float, float]:
    """(v, vy, ω) in base_link from joystick axes (inverse of :func:`encode`)."""
    if robot == "jackal":
        return JACKAL_V_SCALE_MPS * float(axes[1]), 0.0, JACKAL_W_SCALE_RADPS * float(axes[0])
    return (
        float(_spot_value(float(axes[4]), SPOT_LINEAR_SCALE_MPS)),
        float(_spot_value(float(axes[3]), SPOT_LINEAR_SCALE_MPS)),
        float(_spot_value(float(axes[0]), SPOT_ANGULAR_SCALE_RADPS)),
    )
