"""A small generated (SYNTHETIC) home for the review-layer tests: one bag with a camera,
scored by straight_line and move_base (paths stored), and one bag without a camera."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import pytest
from sqlalchemy.engine import Engine

CAMERA_DATASET = "sim-cam"
NO_CAMERA_DATASET = "sim-nocam"
PLANNERS = ("straight_line", "move_base")


@dataclass
class SceneEnv:
    home: Path
    engine: Engine
    scenario_ids: list[int]  # of the camera bag, in time order
    camera_bag_id: int
    no_camera_bag_id: int


@contextmanager
def scene_env(tmp: Path) -> Iterator[SceneEnv]:
    """Generate, ingest and score the two bags in ``tmp`` (SIDEWALK_HOME set meanwhile)."""
    from sqlmodel import Session, col, select

    from server.data.ingest import ingest_paths
    from server.db import migrate
    from server.db.engine import get_engine
    from server.db.models import Bag, Dataset, Scenario
    from server.eval.evaluate import PlannerSpec, evaluate
    from server.sim.generate import generate
    from tests.conftest import _reset_caches, isolated_database

    home = tmp / "home"
    with pytest.MonkeyPatch.context() as mp, isolated_database(mp):
        mp.setenv("SIDEWALK_HOME", str(home))
        for var in ("HOST", "PORT", "CORS_ORIGINS", "MAX_BODY_BYTES"):
            mp.delenv(f"SIDEWALK_API_{var}", raising=False)
        _reset_caches()
        migrate.upgrade()
        engine = get_engine()
        generate(tmp / "cam", bags=1, seconds=30, seed=5, lidar_h_res_deg=4.0, camera=True)
        generate(tmp / "nocam", bags=1, seconds=14, seed=6, lidar_h_res_deg=8.0, camera=False)
        for folder, name in ((tmp / "cam", CAMERA_DATASET), (tmp / "nocam", NO_CAMERA_DATASET)):
            outcomes = ingest_paths([folder], name, engine=engine, home=home)
            assert [o.status for o in outcomes] == ["ingested"]
        evaluate(CAMERA_DATASET, [PlannerSpec(p) for p in PLANNERS], engine=engine, home=home)
        with Session(engine) as s:
            bag_ids = {
                name: s.exec(select(Bag.id).join(Dataset).where(Dataset.name == name)).one()
                for name in (CAMERA_DATASET, NO_CAMERA_DATASET)
            }
            ids = s.exec(
                select(Scenario.id)
                .where(Scenario.bag_id == bag_ids[CAMERA_DATASET])
                .order_by(col(Scenario.k))
            ).all()
        assert len(ids) >= 3, "the generated bag should give several scenarios"
        yield SceneEnv(
            home, engine, [int(i) for i in ids], bag_ids[CAMERA_DATASET], bag_ids[NO_CAMERA_DATASET]
        )
    _reset_caches()


def embedded_node_names(html: str) -> set[str]:
    """Scene node names in a viser ``as_html`` page (decodes ``window.__VISER_EMBED_DATA__``:
    base64 of [uint64 size][zstd of [uint64 n][msgpack of n bytes][buffers]], viser 1.1.1)."""
    import base64
    import re

    import msgspec
    import zstandard

    found = re.search(r'window\.__VISER_EMBED_DATA__="([^"]+)"', html)
    assert found is not None, "no embedded scene in the page"
    raw = base64.b64decode(found.group(1))
    size = int.from_bytes(raw[:8], "little")
    inner = zstandard.ZstdDecompressor().decompress(raw[8:], max_output_size=size)
    n = int.from_bytes(inner[:8], "little")
    meta = msgspec.msgpack.decode(inner[8 : 8 + n])
    return {
        m[1]["name"]
        for m in meta["messages"]
        if isinstance(m[1], dict) and isinstance(m[1].get("name"), str)
    }
