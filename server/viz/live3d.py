"""The live 3-D viewer: a viser server (loopback) with controls for one scenario at a time.

Controls (viser GUI): the time within the 2 s window (a slider; scans taken later are
hidden), one checkbox per scored planner, and previous / next scenario of the dataset (bag
order, then time). ``sidewalk view3d --scenario ID`` runs one in the foreground; the API's
``POST /scenarios/{id}/view3d/live`` starts one inside the server and points it at a scenario.

viser has no authentication: the server binds 127.0.0.1 unless told otherwise, and the scene
is shared by everyone connected (``server.scene``), which suits one reviewer at a desk.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer
from sqlalchemy.engine import Engine
from sqlmodel import Session, col, or_, select

from server.db.models import Bag, Scenario
from server.viz.scene3d import SceneNodes, draw_scenario, show_plans, show_until
from server.viz.scene_payload import SceneData, SceneError

if TYPE_CHECKING:
    import viser

TIME_STEP_S = 0.1  # slider resolution; scans come at 10 Hz


def neighbour(engine: Engine, scenario_id: int, step: int) -> int | None:
    """The next (``step`` = 1) or previous (-1) scenario of the same dataset, or None."""
    with Session(engine) as session:
        row = session.get(Scenario, scenario_id)
        if row is None:
            msg = f"no scenario with id {scenario_id}"
            raise SceneError(msg)
        bag = session.get(Bag, row.bag_id)
        assert bag is not None
        q = select(Scenario.id).join(Bag, col(Bag.id) == col(Scenario.bag_id))
        q = q.where(Bag.dataset_id == bag.dataset_id)
        if step > 0:
            q = q.where(
                or_(
                    col(Scenario.bag_id) > row.bag_id,
                    (col(Scenario.bag_id) == row.bag_id) & (col(Scenario.k) > row.k),
                )
            ).order_by(col(Scenario.bag_id), col(Scenario.k))
        else:
            q = q.where(
                or_(
                    col(Scenario.bag_id) < row.bag_id,
                    (col(Scenario.bag_id) == row.bag_id) & (col(Scenario.k) < row.k),
                )
            ).order_by(col(Scenario.bag_id).desc(), col(Scenario.k).desc())
        return session.exec(q.limit(1)).first()


def describe(data: SceneData) -> str:
    """The markdown shown above the controls."""
    syn = " · **SYNTHETIC**" if data.synthetic else ""
    lines = [
        f"**Scenario {data.scenario_id}** · {data.dataset} · `{data.bag_file}` · "
        f"t = {data.t_s:.2f} s{syn}",
        "",
    ]
    for p in data.plans:
        h = "failed" if p.hausdorff_m == float("inf") else f"H = {p.hausdorff_m:.2f} m"
        stored = "" if p.path_xy_m is not None else " (no stored path)"
        lines.append(f"- {p.label}: {h}{stored}")
    return "\n".join(lines)


class LiveViewer:
    """A running viser server showing one scenario, with time, planner and scenario controls."""

    def __init__(self, engine: Engine, home: Path, *, host: str = "127.0.0.1", port: int = 0):
        import viser

        self.engine = engine
        self.home = home
        self._lock = threading.RLock()
        self.server: viser.ViserServer = viser.ViserServer(host=host, port=port, verbose=False)
        self.host = host
        self.scenario_id: int | None = None
        self.nodes = SceneNodes()
        self.data: SceneData | None = None
        gui = self.server.gui
        self._info = gui.add_markdown("Loading…")
        self._time = gui.add_slider(
            "time in window [s]", min=-2.0, max=0.0, step=TIME_STEP_S, initial_value=0.0
        )
        self._folder = gui.add_folder("planners")
        self._checks: dict[str, Any] = {}
        self._prev = gui.add_button("previous scenario", icon=viser.Icon.ARROW_LEFT)
        self._next = gui.add_button("next scenario", icon=viser.Icon.ARROW_RIGHT)
        self._status = gui.add_markdown("")

        @self._time.on_update
        def _(_: Any) -> None:
            with self._lock:
                show_until(self.server.scene, self.nodes, float(self._time.value))

        @self._prev.on_click
        def _(_: Any) -> None:
            self.step(-1)

        @self._next.on_click
        def _(_: Any) -> None:
            self.step(1)

    @property
    def port(self) -> int:
        return self.server.get_port()

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    def show(self, scenario_id: int) -> SceneData:
        """Load and draw a scenario (detected people computed if not cached)."""
        from server.viz.layers import full_scene

        data = full_scene(self.engine, self.home, scenario_id)
        with self._lock:
            scene = self.server.scene
            scene.reset()
            self.nodes = draw_scenario(scene, data)
            self.data, self.scenario_id = data, scenario_id
            self._time.min = -float(data.history_s)
            self._time.value = 0.0
            for handle in self._checks.values():
                handle.remove()
            self._checks = {}
            with self._folder:
                for label in self.nodes.plans:
                    check = self.server.gui.add_checkbox(label, initial_value=True)
                    check.on_update(self._planners_changed)
                    self._checks[label] = check
            self._info.content = describe(data)
            self._status.content = ""
        return data

    def _planners_changed(self, _: Any) -> None:
        with self._lock:
            visible = {label for label, c in self._checks.items() if c.value}
            show_plans(self.server.scene, self.nodes, visible)

    def step(self, step: int) -> int | None:
        """Show the next (1) or previous (-1) scenario; None (and a note) at either end."""
        if self.scenario_id is None:
            return None
        target = neighbour(self.engine, self.scenario_id, step)
        if target is None:
            self._status.content = "_no " + ("next" if step > 0 else "previous") + " scenario_"
            return None
        self.show(target)
        return target

    def stop(self) -> None:
        self.server.stop()


def view3d(
    scenario: Annotated[int, typer.Option(help="Scenario id to show first.")],
    port: Annotated[
        int, typer.Option(help="Port of the viser server (the next free one if taken).")
    ] = 8080,
    host: Annotated[
        str,
        typer.Option(help="Address to bind; viser has no authentication, keep loopback."),
    ] = "127.0.0.1",
) -> None:
    """Interactive 3-D view of a scenario (viser): LiDAR by height, demonstration, plans,
    people, robot and goal, with controls for the time in the 2 s window, the planners and
    the previous / next scenario. Runs until Ctrl-C."""
    from server.db import migrate
    from server.db.engine import get_engine
    from server.settings import get_settings

    migrate.upgrade()
    engine = get_engine()
    try:
        viewer = LiveViewer(engine, get_settings().home, host=host, port=port)
    except OSError as exc:
        typer.echo(f"error: cannot start the viser server on {host}:{port}: {exc}", err=True)
        raise typer.Exit(2) from exc
    try:
        try:
            viewer.show(scenario)
        except SceneError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from exc
        typer.echo(f"3-D view of scenario {scenario}: {viewer.url}  (Ctrl-C to stop)")
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        viewer.stop()
