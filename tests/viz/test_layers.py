"""Detected people and move_base's costmap: computed once, then served from the disk cache."""

from __future__ import annotations

import io
import shutil

import numpy as np
from PIL import Image

from server.data.queries import load_scenario
from server.perception.people import detect_people
from server.planners.costmap import build_costmap
from server.viz import layers
from server.viz.scene_payload import load_scene
from tests.utils.scenes import SceneEnv


def test_detected_people_are_the_detectors_and_cached(env: SceneEnv) -> None:
    # The scenario with the most detections, so the comparison is not vacuous.
    found = {sid: detect_people(load_scenario(env.engine, sid)) for sid in env.scenario_ids}
    sid = max(found, key=lambda k: len(found[k]))
    assert found[sid], "some scenario of the generated bag has a detected person"
    for folder in (env.home / layers.CACHE_DIR).glob("*/people-*"):
        shutil.rmtree(folder)  # other tests of the package may have computed it already
    assert layers.cached_people(env.home, load_scene(env.engine, env.home, sid)) is None
    layer = layers.detected_people(env.engine, env.home, sid)
    expected = found[sid]
    np.testing.assert_allclose(layer.xy_m, [[p.x_m, p.y_m] for p in expected])
    np.testing.assert_allclose(layer.v_mps, [[p.vx_mps, p.vy_mps] for p in expected])
    cached = layers.cached_people(env.home, load_scene(env.engine, env.home, sid))
    assert cached is not None
    np.testing.assert_array_equal(cached.xy_m, layer.xy_m)
    assert list((env.home / layers.CACHE_DIR).rglob("people-*/*.json"))


def test_costmap_png_holds_the_costs(env: SceneEnv) -> None:
    sid = env.scenario_ids[0]
    png, info = layers.costmap_png(env.engine, env.home, sid)
    cfg = layers.move_base_config(None)  # the generated data is scored with defaults
    sc = load_scenario(env.engine, sid)
    cm = build_costmap(sc, cfg.costmap_config(), cfg.footprint(sc.robot))
    img = np.asarray(Image.open(io.BytesIO(png)))
    assert img.dtype == np.uint8 and img.shape == cm.cost.shape
    np.testing.assert_array_equal(img[::-1], cm.cost)  # row 0 of the PNG is the top (max y)
    assert info["origin_xy_m"] == list(cm.origin_xy_robot)
    assert info["shape_hw"] == list(cm.cost.shape) and info["planner_config_id"] is not None
    again, info_again = layers.costmap_png(env.engine, env.home, sid)
    assert again == png and info_again == info
    inline = layers.costmap_inline(env.engine, env.home, sid)
    assert inline["status"] == "ready" and inline["png_data_url"].startswith("data:image/png;")
