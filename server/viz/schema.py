"""OpenAPI schema of the scene payload (``sidewalk.scene.v1``), for the generated client.

Nullable fields the payload always sends carry a ``None`` default here only because FastAPI
drops ``null`` members from schema examples (fastapi/fastapi#5559).

The route returns the bytes :func:`server.viz.scene_payload.payload_bytes` makes, without
validating them against these models (that would cost more than building the payload);
``tests/api/test_scenes.py`` validates a real payload against :class:`ScenePublic`.
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field


class TypedArray(BaseModel):
    """A numeric array: base64 of its little-endian, row-major bytes."""

    dtype: Literal["float32", "int16"]
    shape: list[int] = Field(description="e.g. [N, 2]; rows first")
    b64: str = Field(description="new Float32Array / Int16Array over the decoded bytes")
    scale_m: float | None = Field(
        default=None, description="integer arrays: multiply by this to get metres"
    )


class ScenarioInfo(BaseModel):
    id: int
    bag_id: int
    bag: str
    dataset: str
    robot: str
    t_s: float = Field(description="s since the bag's first odometry stamp")
    t_ns: int = Field(description="odometry stamp of the pose at t (ns)")
    history_s: float
    has_lidar: bool
    labels: list[str]
    pose_odom: list[float] = Field(description="x, y (m), yaw (rad) of the robot at t in odom")


class RobotShape(BaseModel):
    footprint_xy_m: list[list[float]] = Field(description="polygon in base_link")
    footprint_padded_xy_m: list[list[float]] = Field(description="after costmap padding")


class LidarLayer(BaseModel):
    n_points: int
    n_points_window: int = Field(description="points in the 2 s window before decimation")
    n_scans: int
    decimation: int = Field(description="every k-th point of each scan is kept")
    xyz: TypedArray = Field(description="int16 (n_points, 3) x, y, z in cm (scale_m 0.01)")
    scan_offsets: list[int] = Field(description="n_scans + 1 row offsets, oldest scan first")
    scan_dt_s: list[float] = Field(description="each scan's time minus t (<= 0)")


class PersonItem(BaseModel):
    x_m: float
    y_m: float
    vx_mps: float
    vy_mps: float
    radius_m: float | None = Field(default=None, description="null where the source has no size")
    name: str | None = Field(default=None, description="ground truth: the simulator's id")


class DetectedPeople(BaseModel):
    status: Literal["ready", "deferred"]
    url: str | None = Field(default=None, description="deferred: GET it for the people")
    source: str | None = None
    items: list[PersonItem] | None = None


class TruthPeople(BaseModel):
    source: str
    items: list[PersonItem]


class CostmapLayer(BaseModel):
    status: Literal["ready", "deferred"]
    url: str = Field(description="the greyscale PNG (pixel = cost, row 0 = largest y)")
    origin_xy_m: list[float] = Field(description="lower-left corner of cell [0, 0]")
    resolution_m: float
    shape_hw: list[int]
    planner_config_id: int | None = Field(
        default=None, description="move_base config; null = defaults"
    )
    png_data_url: str | None = Field(default=None, description="ready: the same PNG inline")


class HausdorffPairPublic(BaseModel):
    distance_m: float = Field(description="|path_xy_m - demo_xy_m| = the stored Hausdorff")
    path_xy_m: list[float]
    demo_xy_m: list[float]
    path_index: int
    demo_index: int
    direction: Literal["path_to_demo", "demo_to_path"]


class PlanPublic(BaseModel):
    planner: str
    planner_config_id: int
    config_hash: str
    label: str = Field(description="planner name, '#<config id>' added when it has several")
    hausdorff_m: float | None = Field(description="null for a failed plan (infinite)")
    frechet_m: float | None
    ade_m: float | None
    fde_m: float | None
    compliant: bool
    status: str
    reason: str
    duration_s: float
    n_path: int
    path_stored: bool
    path_xy: TypedArray | None = Field(description="float32 (N, 2); null when not stored")
    hausdorff_pair: HausdorffPairPublic | None


class CameraInfo(BaseModel):
    topics: list[str]
    url: str = Field(description="the frame nearest t (add ?topic= to pick one)")


class ScenePublic(BaseModel):
    """One scenario's review layers, robot frame at t (REP 103), metres."""

    format: Literal["sidewalk.scene.v1"]
    synthetic: bool
    frame: str
    scenario: ScenarioInfo
    eps_m: float
    robot: RobotShape
    goal_xy_m: list[float]
    demo_xy: TypedArray = Field(description="float32 (M, 2) recorded poses t..t_g")
    odom_history: TypedArray = Field(description="float32 (H, 4) dt_s, x_m, y_m, yaw_rad")
    lidar: LidarLayer | None
    people_detected: DetectedPeople
    people_truth: TruthPeople | None
    costmap: CostmapLayer
    plans: list[PlanPublic]
    camera: CameraInfo | None
    view3d_url: str


class PeoplePublic(BaseModel):
    scenario_id: int
    source: str
    items: list[PersonItem]


class LiveViewPublic(BaseModel):
    scenario_id: int
    url: str = Field(description="the live viser page (loopback: open it on this machine)")
    host: str
    port: int


# Examples for the OpenAPI schema (tiny, but real encodings of the arrays they describe).
_BAG = "A_Jackal_SimQuad_SimUnion_Sat_Nov_20_1.bag"
_MOVE_BASE_PATH = {"dtype": "float32", "shape": [3, 2], "b64": "AAAAAAAAAAAAAKBAAAAAP2ZmHkHNzMw9"}
SCENE_EXAMPLE = {
    "format": "sidewalk.scene.v1",
    "synthetic": True,
    "frame": "robot frame at t (REP 103: x forward, y left, z up), metres",
    "scenario": {
        "id": 42,
        "bag_id": 1,
        "bag": _BAG,
        "dataset": "demo-campus",
        "robot": "jackal",
        "t_s": 23.5,
        "t_ns": 1700000023500000000,
        "history_s": 2.0,
        "has_lidar": True,
        "labels": ["Sidewalk", "crowd"],
        "pose_odom": [12.1, -3.4, 0.52],
    },
    "eps_m": 1.0,
    "robot": {
        "footprint_xy_m": [[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165], [0.21, -0.165]],
        "footprint_padded_xy_m": [[-0.31, -0.265], [-0.31, 0.265], [0.31, 0.265], [0.31, -0.265]],
    },
    "goal_xy_m": [10.0, 0.1],
    "demo_xy": {"dtype": "float32", "shape": [3, 2], "b64": "AAAAAAAAAAAAAKBAzcxMPgAAIEHNzMw9"},
    "odom_history": {
        "dtype": "float32",
        "shape": [2, 4],
        "b64": "zczMvc3MTL0AAAAAAAAAAAAAAAAAAAAAAAAAAAAAAAA=",
    },
    "lidar": {
        "n_points": 2,
        "n_points_window": 2,
        "n_scans": 1,
        "decimation": 1,
        "xyz": {"dtype": "int16", "shape": [2, 3], "b64": "ewAAAB4AyABq/3gA", "scale_m": 0.01},
        "scan_offsets": [0, 2],
        "scan_dt_s": [0.0],
    },
    "people_detected": {
        "status": "deferred",
        "url": "/api/v1/scenarios/42/scene/people",
        "source": None,
        "items": None,
    },
    "people_truth": {
        "source": "simulator ground truth",
        "items": [
            {"x_m": 4.2, "y_m": 1.1, "vx_mps": -0.9, "vy_mps": 0.1, "radius_m": None, "name": "p3"}
        ],
    },
    "costmap": {
        "status": "deferred",
        "url": "/api/v1/scenarios/42/costmap.png",
        "origin_xy_m": [-3.0, -3.0],
        "resolution_m": 0.05,
        "shape_hw": [126, 320],
        "planner_config_id": 2,
        "png_data_url": None,
    },
    "plans": [
        {
            "planner": "move_base",
            "planner_config_id": 2,
            "config_hash": "e2dc34560d3d457eced14cc614d69e38be723bc52f999903a449c4b6ff186cbb",
            "label": "move_base",
            "hausdorff_m": 0.5,
            "frechet_m": 0.52,
            "ade_m": 0.21,
            "fde_m": 0.1,
            "compliant": True,
            "status": "ok",
            "reason": "",
            "duration_s": 0.031,
            "n_path": 3,
            "path_stored": True,
            "path_xy": _MOVE_BASE_PATH,
            "hausdorff_pair": {
                "distance_m": 0.3,
                "path_xy_m": [5.0, 0.5],
                "demo_xy_m": [5.0, 0.2],
                "path_index": 1,
                "demo_index": 1,
                "direction": "path_to_demo",
            },
        }
    ],
    "camera": {
        "topics": ["/camera/rgb/image_raw/compressed"],
        "url": "/api/v1/scenarios/42/camera",
    },
    "view3d_url": "/api/v1/scenarios/42/view3d.html",
}
PEOPLE_EXAMPLE = {
    "scenario_id": 42,
    "source": "detector",
    "items": [{"x_m": 4.1, "y_m": 1.0, "vx_mps": -0.8, "vy_mps": 0.1, "radius_m": 0.3}],
}
LIVE_EXAMPLE = {
    "scenario_id": 42,
    "url": "http://127.0.0.1:43561/",
    "host": "127.0.0.1",
    "port": 43561,
}
