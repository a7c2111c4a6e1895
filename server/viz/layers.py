"""Review layers that cost a planner's worth of work, computed on demand and cached on disk.

- detected people (:func:`server.perception.people.detect_people`, about 0.3 s a scenario);
- move_base's costmap (:func:`server.planners.costmap.build_costmap`, about 50 ms) as an 8-bit
  greyscale PNG whose pixel values are the costmap_2d costs themselves.

Both are deterministic in (bag arrays, scenario, parameters), so they are cached under
``SIDEWALK_HOME/cache/scene/<bag sha256>-<ingest params hash>/``, keyed by the odometry index
of the scenario and a hash of the parameters; a re-ingest with other parameters or another
file gets another folder. Files are written to a temporary name and renamed, so a reader never
sees half a file and two requests racing write the same bytes.
"""

from __future__ import annotations

import base64
import dataclasses
import functools
import hashlib
import io
import json
import os
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
from sqlalchemy.engine import Engine
from sqlmodel import Session

from server.db.models import Bag, PlannerConfig, Scenario
from server.viz.scene_payload import (
    PeopleLayer,
    SceneData,
    SceneError,
    load_scene,
    move_base_config,
)

CACHE_DIR = "cache/scene"


def _digest(obj: Any) -> str:
    blob = json.dumps(obj, sort_keys=True, default=str).encode()
    return hashlib.sha256(blob).hexdigest()[:16]


def _cache_folder(home: Path, sha256: str, params_hash: str) -> Path:
    return home / CACHE_DIR / f"{sha256[:16]}-{params_hash[:12]}"


def _write_atomic(path: Path, data: bytes) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp-", suffix=path.suffix)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _rows(engine: Engine, scenario_id: int) -> tuple[Scenario, Bag]:
    with Session(engine) as session:
        row = session.get(Scenario, scenario_id)
        if row is None:
            msg = f"no scenario with id {scenario_id}"
            raise SceneError(msg)
        bag = session.get(Bag, row.bag_id)
        assert bag is not None
        return row, bag


# ---------------------------------------------------------------------------------- people
@functools.cache
def _detector_key() -> str:
    from server.perception.people import PeopleDetectorConfig

    return _digest(dataclasses.asdict(PeopleDetectorConfig()))


def _people_path(home: Path, sha256: str, params_hash: str, odom_index: int) -> Path:
    folder = _cache_folder(home, sha256, params_hash)
    return folder / f"people-{_detector_key()}" / f"{odom_index}.json"


def _people_from_json(items: list[dict[str, float]]) -> PeopleLayer:
    xy = np.array([[p["x_m"], p["y_m"]] for p in items], dtype=np.float64).reshape(-1, 2)
    v = np.array([[p["vx_mps"], p["vy_mps"]] for p in items], dtype=np.float64).reshape(-1, 2)
    r = np.array([p["radius_m"] for p in items], dtype=np.float64)
    return PeopleLayer(xy_m=xy, v_mps=v, radius_m=r, source="detector")


def cached_people(home: Path, data: SceneData) -> PeopleLayer | None:
    """Detected people of a loaded scene if already computed, else None (never computes)."""
    path = _people_path(home, data.bag_sha256, data.bag_params_hash, data.odom_index)
    try:
        return _people_from_json(json.loads(path.read_bytes()))
    except (OSError, ValueError, KeyError):
        return None  # absent, or a damaged file that the next computation overwrites


def detected_people(engine: Engine, home: Path, scenario_id: int) -> PeopleLayer:
    """Detected people of a scenario (robot frame at t), from the cache or computed now."""
    from server.data.queries import load_scenario
    from server.perception.people import detect_people

    row, bag = _rows(engine, scenario_id)
    path = _people_path(home, bag.sha256, bag.params_hash, row.odom_index)
    try:
        return _people_from_json(json.loads(path.read_bytes()))
    except (OSError, ValueError, KeyError):
        pass
    sc = load_scenario(engine, scenario_id, with_scans=True)
    people = detect_people(sc) if sc.has_lidar else []
    items = [
        {
            "x_m": p.x_m,
            "y_m": p.y_m,
            "vx_mps": p.vx_mps,
            "vy_mps": p.vy_mps,
            "radius_m": p.radius_m,
        }
        for p in people
    ]
    _write_atomic(path, json.dumps(items).encode())
    return _people_from_json(items)


def with_people(data: SceneData, people: PeopleLayer | None) -> SceneData:
    """``data`` with its detected-people layer set."""
    return dataclasses.replace(data, people_detected=people)


# --------------------------------------------------------------------------------- costmap
def costmap_png(engine: Engine, home: Path, scenario_id: int) -> tuple[bytes, dict[str, Any]]:
    """move_base's costmap of the scenario as a greyscale PNG, and where it lies.

    Pixel value = costmap_2d cost (0 free .. 252 inflated, 253 inscribed, 254 lethal,
    255 unknown). PNG row 0 is the grid's TOP row (largest y), the image convention, so the
    image drawn with its top-left corner at (origin_x, origin_y + H * resolution) and y
    pointing down lies where the grid lies. The config is that of the newest move_base
    config scored on the scenario (defaults where none is).
    """
    from PIL import Image

    from server.data.queries import load_scenario
    from server.planners.costmap import build_costmap

    row, bag = _rows(engine, scenario_id)
    pc = _move_base_row(engine, scenario_id)
    cfg = move_base_config(pc.config if pc is not None else None)
    info = {"planner_config_id": pc.id if pc is not None else None}
    key = _digest(dataclasses.asdict(cfg.costmap_config()) | {"pad": cfg.footprint(bag.robot)})
    folder = _cache_folder(home, bag.sha256, bag.params_hash)
    path = folder / f"costmap-{key}" / f"{row.odom_index}.png"
    meta_path = path.with_suffix(".json")
    try:
        return path.read_bytes(), json.loads(meta_path.read_bytes())
    except (OSError, ValueError):
        pass
    sc = load_scenario(engine, scenario_id, with_scans=True)
    cm = build_costmap(sc, cfg.costmap_config(), cfg.footprint(sc.robot))
    buf = io.BytesIO()
    Image.fromarray(np.ascontiguousarray(cm.cost[::-1], dtype=np.uint8)).save(buf, format="PNG")
    info |= {
        "origin_xy_m": list(cm.origin_xy_robot),
        "resolution_m": cm.resolution_m,
        "shape_hw": list(cm.cost.shape),
    }
    _write_atomic(meta_path, json.dumps(info).encode())
    _write_atomic(path, buf.getvalue())
    return buf.getvalue(), info


def costmap_inline(engine: Engine, home: Path, scenario_id: int) -> dict[str, Any]:
    """The payload's ready costmap layer: the PNG as a data URL plus where it lies."""
    png, info = costmap_png(engine, home, scenario_id)
    url = "data:image/png;base64," + base64.b64encode(png).decode("ascii")
    return {"status": "ready", "png_data_url": url, **info}


def _move_base_row(engine: Engine, scenario_id: int) -> PlannerConfig | None:
    from sqlmodel import col, select

    from server.db.models import Score

    with Session(engine) as session:
        return session.exec(
            select(PlannerConfig)
            .join(Score, col(Score.planner_config_id) == col(PlannerConfig.id))
            .where(Score.scenario_id == scenario_id, PlannerConfig.planner == "move_base")
            .order_by(col(PlannerConfig.created_at).desc(), col(PlannerConfig.id).desc())
        ).first()


def full_scene(engine: Engine, home: Path, scenario_id: int) -> SceneData:
    """The scene with every layer, detected people included (computed if not cached)."""
    data = load_scene(engine, home, scenario_id)
    return with_people(data, detected_people(engine, home, scenario_id))
