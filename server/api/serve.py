"""Serve the REST API with uvicorn (``sidewalk serve``, the end of ``sidewalk demo``)."""

from __future__ import annotations

from server.api.config import ApiSettings


def serve_settings(
    *,
    host: str | None = None,
    port: int | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
) -> ApiSettings:
    """The API settings in force with the given overrides (None: keep the setting)."""
    overrides = {"host": host, "port": port, "jobs_workers": workers, "jobs_scheduler": scheduler}
    return ApiSettings.from_settings().model_copy(
        update={k: v for k, v in overrides.items() if v is not None}
    )


def serve(settings: ApiSettings) -> None:
    """Run the app and its job runner until interrupted (Ctrl-C)."""
    import uvicorn

    from server.api.main import create_app

    uvicorn.run(create_app(settings), host=settings.host, port=settings.port)
