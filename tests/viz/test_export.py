"""Self-contained 3-D pages: drawn by the export server, cached on disk by scenario+results."""

from __future__ import annotations

import socket
from collections.abc import Iterator

import pytest
from sqlmodel import Session, select

from server.db.models import Score
from server.viz import export
from server.viz.scene_payload import load_scene
from tests.utils.scenes import PLANNERS, SceneEnv, embedded_node_names


@pytest.fixture(scope="module")
def viewer() -> Iterator[export.ExportViewer]:
    v = export.ExportViewer()
    yield v
    v.close()


def test_page_holds_the_scene_and_is_cached(env: SceneEnv, viewer) -> None:  # noqa: ANN001
    scenes = {sid: load_scene(env.engine, env.home, sid) for sid in env.scenario_ids}
    sid = next(k for k, d in scenes.items() if d.people_truth and d.people_truth.names)
    page = export.view3d_html(env.engine, env.home, sid, viewer)
    names = embedded_node_names(page.decode())
    want = {"/grid", "/demo", "/robot/body", "/goal", "/lidar/scan_00", "/people/truth/velocity"}
    want |= {f"/plans/{p}" for p in PLANNERS} | {f"/plans/{p}/hausdorff" for p in PLANNERS}
    truth = scenes[sid].people_truth
    assert truth is not None
    want |= {f"/people/truth/{n}" for n in truth.names}
    assert want <= names
    cached = list((env.home / export.CACHE_DIR).glob(f"{sid}-*.html"))
    assert len(cached) == 1 and cached[0].read_bytes() == page
    assert export.view3d_html(env.engine, env.home, sid, viewer) == page


def test_reset_drops_the_previous_scenario(env: SceneEnv, viewer) -> None:  # noqa: ANN001
    a, b = env.scenario_ids[0], env.scenario_ids[-1]
    page_a = viewer.html(export.full_scene(env.engine, env.home, a)).encode()
    page_b = viewer.html(export.full_scene(env.engine, env.home, b)).encode()
    # Same node names, different content: b's page is not a's plus b's.
    assert embedded_node_names(page_a.decode()) >= {"/demo", "/goal"}
    assert page_a != page_b
    assert page_b.count(b"__VISER_EMBED_DATA__") == 1


def test_key_follows_the_stored_results(env: SceneEnv) -> None:
    sid = env.scenario_ids[0]
    before = export.page_key(env.engine, sid)
    assert export.page_key(env.engine, sid) == before
    with Session(env.engine) as s:
        row = s.exec(select(Score).where(Score.scenario_id == sid)).first()
        assert row is not None
        kept = row.model_dump(exclude={"id"})
        s.delete(row)
        s.commit()
    without = export.page_key(env.engine, sid)
    assert without != before
    with Session(env.engine) as s:  # the same result again (other tests share the data)
        s.add(Score(**kept))
        s.commit()
    assert export.page_key(env.engine, sid) not in (before, without)  # a new score id


def test_export_server_binds_loopback_and_stops(viewer) -> None:  # noqa: ANN001
    port = viewer.port
    assert port is not None  # started by the tests above
    with socket.create_connection(("127.0.0.1", port), timeout=2):
        pass
    viewer.close()
    assert viewer.port is None
    with pytest.raises(OSError), socket.create_connection(("127.0.0.1", port), timeout=2):
        pass
