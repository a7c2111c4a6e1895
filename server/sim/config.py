"""Frozen configuration of the simulated robots, sensors and recording rates.

Values follow SCAND's robots (see the module docstrings of ``bag_writer`` and ``teleop``):
topic names per robot, the base_link→velodyne mounting, and speed limits.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

RobotName = Literal["jackal", "spot"]
FamilyName = Literal["campus", "lab"]

EPOCH_BASE_S = 1_700_000_000  # header stamps = this + sim time (no wall clock anywhere)


@dataclass(frozen=True)
class RobotSpec:
    """One robot as SCAND recorded it."""

    name: RobotName
    file_token: str  # "Jackal" / "Spot" in SCAND file names
    odom_topic: str
    joy_topic: str
    camera_topic: str
    lidar_xyz_base_m: tuple[float, float, float]  # base_link → velodyne translation
    radius_m: float  # circular footprint used for clearance
    v_max_mps: float  # hard limit of the platform
    v_cruise_mps: float  # what a careful tele-operator drives in the open
    w_max_radps: float
    a_max_mps2: float  # comfortable acceleration
    d_max_mps2: float  # comfortable deceleration
    holonomic: bool  # Spot may side-step (small lateral velocity)


JACKAL = RobotSpec(
    name="jackal",
    file_token="Jackal",
    odom_topic="/jackal_velocity_controller/odom",
    joy_topic="/bluetooth_teleop/joy",
    camera_topic="/camera/rgb/image_raw/compressed",
    lidar_xyz_base_m=(0.22, 0.0, 0.38),
    radius_m=0.32,
    v_max_mps=2.0,
    v_cruise_mps=1.35,
    w_max_radps=1.4,
    a_max_mps2=0.8,
    d_max_mps2=1.6,
    holonomic=False,
)

SPOT = RobotSpec(
    name="spot",
    file_token="Spot",
    odom_topic="/odom",
    joy_topic="/joystick",
    camera_topic="/image_raw/compressed",
    lidar_xyz_base_m=(0.0, 0.0, 0.86),
    radius_m=0.45,
    v_max_mps=1.6,
    v_cruise_mps=1.2,
    w_max_radps=1.2,
    a_max_mps2=0.7,
    d_max_mps2=1.4,
    holonomic=True,
)

ROBOTS: dict[str, RobotSpec] = {"jackal": JACKAL, "spot": SPOT}


@dataclass(frozen=True)
class LidarSpec:
    """Velodyne VLP-16 as the ROS driver publishes it."""

    elevations_deg: tuple[float, ...] = tuple(float(e) for e in range(-15, 16, 2))  # ring 0 lowest
    h_res_deg: float = 2.0
    range_min_m: float = 0.4
    range_max_m: float = 100.0
    rate_hz: float = 10.0
    range_noise_m: float = 0.01  # 1-sigma, deterministic per seed


@dataclass(frozen=True)
class CameraSpec:
    """Small front camera frames rendered from a 2D ray cast."""

    width_px: int = 96
    height_px: int = 72
    hfov_deg: float = 90.0
    rate_hz: float = 5.0
    jpeg_quality: int = 80
    height_m: float = 0.5  # above ground; the picture is schematic anyway


@dataclass(frozen=True)
class RatesSpec:
    """Recording rates (Hz)."""

    odom_hz: float = 50.0  # also /tf and the joystick
    people_hz: float = 10.0
