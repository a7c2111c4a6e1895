"""Review-dashboard data: the scene payload, its deferred layers, camera frames, 3-D views.

The payload (``GET /scenarios/{id}/scene``) is everything the bird's-eye canvas draws, built
from stored rows and memory-mapped arrays only (no planner runs). Detected people and
move_base's costmap cost a planner's worth of work: the payload embeds them when already
cached on disk and otherwise gives the URL that computes them (``status: "deferred"``).
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

from fastapi import APIRouter, Query, Request, Response
from fastapi.responses import HTMLResponse

from server.api.deps import EngineDep, ExperimenterDep
from server.api.errors import ApiError, not_found, responses
from server.api.models import id_path
from server.data.bag_arrays import BagArraysError
from server.viz.scene_payload import MAX_POINTS, SceneError
from server.viz.schema import (
    LIVE_EXAMPLE,
    PEOPLE_EXAMPLE,
    SCENE_EXAMPLE,
    LiveViewPublic,
    PeoplePublic,
    ScenePublic,
)

router = APIRouter()

_JPEG = {"content": {"image/jpeg": {"schema": {"type": "string", "format": "binary"}}}}
_PNG = {"content": {"image/png": {"schema": {"type": "string", "format": "binary"}}}}
_HTML = {"content": {"text/html": {"schema": {"type": "string"}}}}


def _home() -> Path:
    from server.settings import get_settings

    return get_settings().home


def _lookup_errors(exc: Exception) -> ApiError:
    if isinstance(exc, SceneError | LookupError):
        return not_found(str(exc))
    return ApiError(404, f"{exc}", detail={"reason": "bag_arrays_missing"})


def _url_for(request: Request) -> Any:
    names = {
        "people": "read_scene_people",
        "costmap": "read_scene_costmap",
        "camera": "read_scenario_camera",
        "view3d": "read_scene_view3d",
    }

    def url_for(kind: str, scenario_id: int) -> str:
        return str(request.app.url_path_for(names[kind], id=str(scenario_id)))

    return url_for


@router.get(
    "/scenarios/{id}/scene",
    tags=["scenes"],
    response_class=Response,
    summary="Scene payload for the review canvas",
    responses={
        200: {
            "model": ScenePublic,
            "description": "the scene (format sidewalk.scene.v1)",
            "content": {"application/json": {"example": SCENE_EXAMPLE}},
        },
        **responses(404, 422),
    },
)
def read_scene(
    request: Request,
    engine: EngineDep,
    id: Annotated[int, id_path("scenario", 42)],
    *,
    max_points: Annotated[
        int,
        Query(ge=1, le=5_000_000, description="cap on LiDAR points (every k-th of each scan)"),
    ] = MAX_POINTS,
    people: Annotated[
        Literal["cached", "compute"],
        Query(description="detected people: embed if cached (else deferred), or compute now"),
    ] = "cached",
    costmap: Annotated[
        Literal["deferred", "inline"],
        Query(description="move_base's costmap: a URL to fetch, or a PNG data URL (~50 ms)"),
    ] = "deferred",
) -> Response:
    """Everything the bird's-eye canvas draws for one scenario, in the robot frame at t: the
    2 s LiDAR window (int16 cm, scans oldest first, with their times), the demonstration,
    goal, footprint, odometry trail, every stored score with its stored path and the pair of
    points realising its Hausdorff distance, simulator ground-truth people (synthetic bags),
    detected people and move_base's costmap (embedded, or deferred to their own URLs).
    Arrays are ``{"dtype", "shape", "b64"}`` (little-endian, row-major)."""
    from server.viz import layers
    from server.viz.scene_payload import load_scene, payload_bytes, payload_dict

    home = _home()
    try:
        data = load_scene(engine, home, id, max_points=max_points)
        found = (
            layers.detected_people(engine, home, id)
            if people == "compute"
            else layers.cached_people(home, data)
        )
        data = layers.with_people(data, found)
        inline = layers.costmap_inline(engine, home, id) if costmap == "inline" else None
    except (SceneError, LookupError, BagArraysError) as exc:
        raise _lookup_errors(exc) from exc
    body = payload_bytes(payload_dict(data, url_for=_url_for(request), costmap=inline))
    return Response(content=body, media_type="application/json")


@router.get(
    "/scenarios/{id}/scene/people",
    tags=["scenes"],
    response_model=PeoplePublic,
    summary="Detected people of a scenario",
    responses={
        200: {"content": {"application/json": {"example": PEOPLE_EXAMPLE}}},
        **responses(404, 422),
    },
)
def read_scene_people(engine: EngineDep, id: Annotated[int, id_path("scenario", 42)]) -> Any:
    """People detected in the 2 s of LiDAR (robot frame at t, velocities in m/s): computed
    on first request (about 0.3 s) and cached on disk."""
    from server.viz.layers import detected_people

    try:
        layer = detected_people(engine, _home(), id)
    except (SceneError, LookupError, BagArraysError) as exc:
        raise _lookup_errors(exc) from exc
    items = [
        {
            "x_m": float(layer.xy_m[i, 0]),
            "y_m": float(layer.xy_m[i, 1]),
            "vx_mps": float(layer.v_mps[i, 0]),
            "vy_mps": float(layer.v_mps[i, 1]),
            "radius_m": None if layer.radius_m is None else float(layer.radius_m[i]),
        }
        for i in range(layer.xy_m.shape[0])
    ]
    return {"scenario_id": id, "source": layer.source, "items": items}


@router.get(
    "/scenarios/{id}/costmap.png",
    tags=["scenes"],
    response_class=Response,
    summary="move_base's costmap of a scenario (PNG)",
    responses={200: {**_PNG, "description": "greyscale, pixel = cost"}, **responses(404, 422)},
)
def read_scene_costmap(engine: EngineDep, id: Annotated[int, id_path("scenario", 42)]) -> Response:
    """The costmap_2d grid move_base plans on (the newest scored move_base config, defaults
    otherwise) as an 8-bit greyscale PNG: pixel = cost (0 free, 253 inscribed, 254 lethal,
    255 unknown), row 0 = largest y. Where it lies: the ``X-Costmap-Origin-Xy-M``,
    ``X-Costmap-Resolution-M`` headers, and the scene payload's ``costmap``."""
    from server.viz.layers import costmap_png

    try:
        png, info = costmap_png(engine, _home(), id)
    except (SceneError, LookupError, BagArraysError) as exc:
        raise _lookup_errors(exc) from exc
    headers = {
        "X-Costmap-Origin-Xy-M": ",".join(str(v) for v in info["origin_xy_m"]),
        "X-Costmap-Resolution-M": str(info["resolution_m"]),
        "Cache-Control": "private, max-age=3600",
    }
    return Response(content=png, media_type="image/png", headers=headers)


# --------------------------------------------------------------------------------- camera
def _frame_response(get_frame: Any) -> Response:
    from server.viz.camera import CameraError

    try:
        frame = get_frame()
    except CameraError as exc:
        raise ApiError(404, str(exc), detail=exc.detail) from exc
    except (SceneError, LookupError, BagArraysError) as exc:
        raise _lookup_errors(exc) from exc
    headers = {
        "X-Frame-Topic": frame.topic,
        "X-Frame-T-Ns": str(frame.t_ns),
        "X-Frame-Dt-S": f"{frame.dt_s:.4f}",
        "Cache-Control": "private, max-age=3600",
    }
    return Response(content=frame.data, media_type=frame.media_type, headers=headers)


_CAMERA_DOC = (
    "The compressed camera frame recorded nearest the time (JPEG as recorded, or PNG); "
    "headers name the topic, the frame's bag time (``X-Frame-T-Ns``) and its offset from the "
    "time asked (``X-Frame-Dt-S``). 404 with ``detail.reason`` ``no_camera`` when the bag has "
    "no camera (show a placeholder), ``bag_file_missing`` when the original bag is gone."
)


@router.get(
    "/scenarios/{id}/camera",
    tags=["scenes"],
    response_class=Response,
    summary="Camera frame nearest a scenario's t",
    responses={200: {**_JPEG, "description": "the frame"}, **responses(404, 422)},
    description=_CAMERA_DOC,
)
def read_scenario_camera(
    engine: EngineDep,
    id: Annotated[int, id_path("scenario", 42)],
    *,
    dt: Annotated[
        float, Query(ge=-60, le=60, description="s relative to the scenario's t, e.g. -1.5")
    ] = 0.0,
    topic: Annotated[str | None, Query(description="camera topic (default: the first)")] = None,
) -> Response:
    from server.viz.camera import scenario_frame

    return _frame_response(lambda: scenario_frame(engine, _home(), id, dt_s=dt, topic=topic))


@router.get(
    "/bags/{id}/camera",
    tags=["scenes"],
    response_class=Response,
    summary="Camera frame of a bag nearest a time",
    responses={200: {**_JPEG, "description": "the frame"}, **responses(404, 422)},
    description=_CAMERA_DOC,
)
def read_bag_camera(
    engine: EngineDep,
    id: Annotated[int, id_path("bag")],
    *,
    t: Annotated[float, Query(ge=0, le=1e6, description="s since the bag's first odometry")],
    topic: Annotated[str | None, Query(description="camera topic (default: the first)")] = None,
) -> Response:
    from server.viz.camera import bag_frame

    return _frame_response(lambda: bag_frame(engine, _home(), id, t_s=t, topic=topic))


# -------------------------------------------------------------------------------- 3-D views
@router.get(
    "/scenarios/{id}/view3d.html",
    tags=["scenes"],
    response_class=HTMLResponse,
    summary="Self-contained 3-D view of a scenario (viser)",
    responses={200: {**_HTML, "description": "the page"}, **responses(404, 422)},
)
def read_scene_view3d(
    request: Request, engine: EngineDep, id: Annotated[int, id_path("scenario", 42)]
) -> HTMLResponse:
    """A viser page (``scene.as_html()``, no server needed to view it, e.g. in an iframe):
    LiDAR coloured by height, demonstration, stored plans with their Hausdorff segments,
    people, robot, goal and a ground grid. Cached on disk per scenario and set of results;
    the first request computes the detected people (about 0.5 s)."""
    from server.viz.export import view3d_html, viewers_of

    try:
        page = view3d_html(engine, _home(), id, viewers_of(request.app.state).export())
    except (SceneError, LookupError, BagArraysError) as exc:
        raise _lookup_errors(exc) from exc
    return HTMLResponse(content=page)


@router.post(
    "/scenarios/{id}/view3d/live",
    tags=["scenes"],
    response_model=LiveViewPublic,
    summary="Point the live 3-D viewer at a scenario",
    responses={
        200: {"content": {"application/json": {"example": LIVE_EXAMPLE}}},
        **responses(401, 403, 404, 422),
    },
)
def start_live_view(
    request: Request,
    engine: EngineDep,
    _token: ExperimenterDep,
    id: Annotated[int, id_path("scenario", 42)],
) -> Any:
    """Start the live viser server (127.0.0.1, a free port) if it is not running and show
    the scenario there; its GUI steps through the window's time, the planners and the
    dataset's scenarios. Loopback only: the URL opens on the machine running the server."""
    from server.viz.export import viewers_of

    live = viewers_of(request.app.state).live(engine, _home())
    try:
        live.show(id)
    except (SceneError, LookupError, BagArraysError) as exc:
        raise _lookup_errors(exc) from exc
    return {"scenario_id": id, "url": live.url, "host": live.host, "port": live.port}


@router.delete(
    "/view3d/live",
    tags=["scenes"],
    status_code=204,
    response_class=Response,
    summary="Stop the live 3-D viewer",
    responses=responses(401, 403, 404),
)
def stop_live_view(request: Request, _token: ExperimenterDep) -> Response:
    """Stop the live viser server; 404 when none is running."""
    from server.viz.export import viewers_of

    if not viewers_of(request.app.state).stop_live():
        raise not_found("the live 3-D viewer is not running")
    return Response(status_code=204)
