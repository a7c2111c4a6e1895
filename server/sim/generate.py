"""Public entry point: write synthetic SCAND-format ROS1 bags and their sidecars.

``generate(outdir, family=..., robot=..., bags=..., seed=...)`` writes ``bags`` files named
like SCAND's (``A_Jackal_SimPlaza_SimLibrary_Mon_Dec_14_1.bag``; places contain "Sim"), plus
``tags.csv``, ``situations.csv`` and ``SYNTHETIC.md``. Each bag is first written to a hidden
temporary name in ``outdir`` and renamed when complete, so an interrupted run never leaves a
truncated bag under a final name. Existing bags are never overwritten.

Everything derives from the arguments through ``numpy.random.default_rng`` streams (no wall
clock), so the same arguments give byte-identical output.
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Callable
from pathlib import Path
from typing import Literal

import numpy as np

from server.sim.config import ROBOTS
from server.sim.episode import simulate_bag
from server.sim.scene import build_scene
from server.sim.sidecars import update_situations, update_synthetic_md, update_tags

GENERATOR_VERSION = 1

CAMPUS_PLACES = (
    "SimPlaza",
    "SimLibrary",
    "SimUnion",
    "SimGym",
    "SimHall",
    "SimTower",
    "SimQuad",
    "SimCafe",
    "SimStadium",
    "SimMuseum",
)
LAB_PLACES = ("SimLab", "SimLabAnnex", "SimLabWest")


def bag_name(family: str, robot: str, seed: int, bag_id: int) -> str:
    """SCAND-style file name; date, prefix and places are drawn from the seed and id."""
    rng = np.random.default_rng([seed, bag_id, 1009])
    prefix = "A" if rng.random() < 0.6 else "B"
    places = CAMPUS_PLACES if family == "campus" else LAB_PLACES
    a, b = rng.choice(len(places), 2, replace=False)
    src = places[a]
    dst = places[b] if family == "campus" else places[a]  # lab runs start and end in the lab
    day = dt.date(2021, 10, 1) + dt.timedelta(days=int(rng.integers(0, 80)))
    token = ROBOTS[robot].file_token
    return f"{prefix}_{token}_{src}_{dst}_{day.strftime('%a_%b_%d')}_{bag_id}.bag"


def generate(
    outdir: Path,
    *,
    family: Literal["campus", "lab"] = "campus",
    robot: Literal["jackal", "spot"] = "jackal",
    bags: int = 1,
    seconds: float = 120.0,
    seed: int = 0,
    lidar_h_res_deg: float = 2.0,
    camera: bool = True,
    first_id: int = 1,
    progress: Callable[[float], None] | None = None,
) -> list[Path]:
    """Write ``bags`` synthetic bags into ``outdir`` and merge the sidecars; return the paths."""
    if family not in ("campus", "lab"):
        raise ValueError(f"family must be 'campus' or 'lab', not {family!r}")
    if robot not in ROBOTS:
        raise ValueError(f"robot must be 'jackal' or 'spot', not {robot!r}")
    if bags < 1:
        raise ValueError(f"bags must be at least 1, not {bags}")
    if not 1.0 <= seconds <= 3600.0:
        raise ValueError(f"seconds must be between 1 and 3600, not {seconds}")
    if not 0.1 <= lidar_h_res_deg <= 10.0:
        raise ValueError(f"lidar_h_res_deg must be between 0.1 and 10, not {lidar_h_res_deg}")
    if first_id < 0:
        raise ValueError(f"first_id must be non-negative, not {first_id}")
    outdir = Path(outdir)
    names = [bag_name(family, robot, seed, first_id + k) for k in range(bags)]
    if len(set(names)) != len(names):
        raise ValueError("bag names collide; use distinct ids")
    existing = [n for n in names if (outdir / n).exists()]
    if existing:
        raise ValueError(
            f"refusing to overwrite existing bag(s) in {outdir}: {', '.join(existing)}"
        )
    outdir.mkdir(parents=True, exist_ok=True)
    scene = build_scene(family, seed)
    spec = ROBOTS[robot]
    paths: list[Path] = []
    for k, name in enumerate(names):
        bag_id = first_id + k
        final = outdir / name
        tmp = outdir / f".{name}.partial"
        tmp.unlink(missing_ok=True)
        params = {
            "synthetic": True,
            "generator": "sidewalk",
            "generator_version": GENERATOR_VERSION,
            "family": family,
            "robot": robot,
            "seed": seed,
            "bag_id": bag_id,
            "seconds": seconds,
            "lidar_h_res_deg": lidar_h_res_deg,
            "camera": camera,
            "odom_frame": "world (drift-free odometry)",
        }

        def sub_progress(frac: float, k: int = k) -> None:
            if progress is not None:
                progress((k + frac) / bags)

        try:
            result = simulate_bag(
                tmp,
                scene,
                spec,
                seed=seed,
                bag_id=bag_id,
                seconds=seconds,
                lidar_h_res_deg=lidar_h_res_deg,
                camera=camera,
                marker=params,
                progress=sub_progress,
            )
            if final.exists():  # appeared while we were writing: still never overwrite
                raise ValueError(f"refusing to overwrite existing bag {final}")
            tmp.rename(final)
        finally:
            tmp.unlink(missing_ok=True)
        update_tags(outdir, {name: result.tags})
        update_situations(outdir, {name: result.situations})
        update_synthetic_md(outdir, {name: params})
        paths.append(final)
    if progress is not None:
        progress(1.0)
    return paths
