"""Self-contained 3-D pages (``scene.as_html()``) from one long-lived loopback viser server.

viser serialises only a running server's scene, so one "export" server (127.0.0.1, port 0:
nothing else can reach it, and no fixed port can clash) is started on first use and reused:
``scene.reset()`` really drops the previous nodes. A lock serialises reset, draw and
``as_html``, as the scene is shared. Pages are cached on disk under
``SIDEWALK_HOME/cache/view3d``; the key covers the scenario, its bag's content and ingest
parameters, the ids of its stored scores and paths (a new evaluation gives a new page) and
:data:`PAGE_VERSION` (bump it when the drawing changes).

:class:`Viewers` holds the export server and the live one (:mod:`server.viz.live3d`) for the
API; the app's lifespan closes it on shutdown.
"""

from __future__ import annotations

import hashlib
import json
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

from sqlalchemy.engine import Engine
from sqlmodel import Session, col, select

from server.db.models import Bag, Scenario, Score, ScorePath
from server.viz.layers import _write_atomic, full_scene
from server.viz.scene3d import draw_scenario
from server.viz.scene_payload import SceneData, SceneError

if TYPE_CHECKING:
    import viser

    from server.viz.live3d import LiveViewer

PAGE_VERSION = 1
CACHE_DIR = "cache/view3d"
LOOPBACK = "127.0.0.1"


def page_key(engine: Engine, scenario_id: int) -> str:
    """The cache key of a scenario's page (see the module docstring)."""
    with Session(engine) as session:
        row = session.get(Scenario, scenario_id)
        if row is None:
            msg = f"no scenario with id {scenario_id}"
            raise SceneError(msg)
        bag = session.get(Bag, row.bag_id)
        assert bag is not None
        scores = session.exec(
            select(Score.id, Score.planner_config_id)
            .where(Score.scenario_id == scenario_id)
            .order_by(col(Score.id))
        ).all()
        paths = session.exec(
            select(ScorePath.id)
            .where(ScorePath.scenario_id == scenario_id)
            .order_by(col(ScorePath.id))
        ).all()
    blob: dict[str, Any] = {
        "v": PAGE_VERSION,
        "scenario": scenario_id,
        "bag": [bag.sha256, bag.params_hash, row.odom_index],
        "scores": [list(s) for s in scores],
        "paths": list(paths),
    }
    return hashlib.sha256(json.dumps(blob, sort_keys=True).encode()).hexdigest()[:20]


class ExportViewer:
    """The export server: started on first use, one scene at a time under a lock."""

    def __init__(self) -> None:
        self._server: viser.ViserServer | None = None
        self._lock = threading.Lock()

    def html(self, data: SceneData) -> str:
        """The self-contained page of one scene."""
        import viser

        with self._lock:
            if self._server is None:
                self._server = viser.ViserServer(host=LOOPBACK, port=0, verbose=False)
            scene = self._server.scene
            scene.reset()
            draw_scenario(scene, data)
            return scene.as_html()

    @property
    def port(self) -> int | None:
        """The loopback port of the running export server (None before first use)."""
        return None if self._server is None else self._server.get_port()

    def close(self) -> None:
        with self._lock:
            if self._server is not None:
                self._server.stop()
                self._server = None


def view3d_html(engine: Engine, home: Path, scenario_id: int, viewer: ExportViewer) -> bytes:
    """The scenario's page from the disk cache, or drawn now and cached."""
    path = home / CACHE_DIR / f"{scenario_id}-{page_key(engine, scenario_id)}.html"
    try:
        return path.read_bytes()
    except OSError:
        pass
    page = viewer.html(full_scene(engine, home, scenario_id)).encode()
    _write_atomic(path, page)
    return page


class Viewers:
    """The API's viser servers, each started on first use (none costs anything until then)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._export: ExportViewer | None = None
        self._live: LiveViewer | None = None

    def export(self) -> ExportViewer:
        with self._lock:
            if self._export is None:
                self._export = ExportViewer()
            return self._export

    def live(self, engine: Engine, home: Path) -> LiveViewer:
        """The live server (loopback, a free port), started on first call."""
        from server.viz.live3d import LiveViewer

        with self._lock:
            if self._live is None:
                self._live = LiveViewer(engine, home, host=LOOPBACK, port=0)
            return self._live

    def stop_live(self) -> bool:
        """Stop the live server; False when none was running."""
        with self._lock:
            live, self._live = self._live, None
        if live is None:
            return False
        live.stop()
        return True

    def close(self) -> None:
        """Stop every server started (the app's shutdown)."""
        self.stop_live()
        with self._lock:
            export, self._export = self._export, None
        if export is not None:
            export.close()


def viewers_of(state: Any) -> Viewers:
    """The :class:`Viewers` of an app's ``state`` (created on first use)."""
    viewers = getattr(state, "viewers", None)
    if viewers is None:
        # Two first requests racing would make two holders; the loser's servers would leak.
        with _state_lock:
            viewers = getattr(state, "viewers", None)
            if viewers is None:
                viewers = Viewers()
                state.viewers = viewers
    return viewers


def close_viewers(state: Any) -> None:
    """Stop the viser servers an app started (called by its lifespan on shutdown)."""
    viewers = getattr(state, "viewers", None)
    if viewers is not None:
        viewers.close()


_state_lock = threading.Lock()
