from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Query, Response

from server.api import services
from server.api.deps import EngineDep, SessionDep
from server.api.errors import responses
from server.api.models import CdfPublic, CompliancePublic

router = APIRouter(prefix="/results", tags=["results"])

DatasetQuery = Annotated[str, Query(description="dataset name", examples=["demo-campus"])]


def _csv(value: str | None) -> list[str]:
    return [v.strip() for v in (value or "").split(",") if v.strip()]


@router.get("/cdf", response_model=CdfPublic, responses=responses(404, 422))
def read_cdf(
    session: SessionDep,
    engine: EngineDep,
    dataset: DatasetQuery,
    planners: Annotated[str | None, Query(description="comma-separated planner names")] = None,
) -> Any:
    """The paper's curve: % of scenarios with Hausdorff <= each threshold, per planner config."""
    rows = services.scores_of(session, engine, dataset, _csv(planners))
    services.require_rows(rows, dataset)
    return services.cdf_series(rows, dataset)


@router.get("/compliance", response_model=CompliancePublic, responses=responses(404, 422))
def read_compliance(session: SessionDep, engine: EngineDep, dataset: DatasetQuery) -> Any:
    """Per planner config: n, % <= 1 m, % > 3 m, median, p90; and per tag and situation."""
    rows = services.scores_of(session, engine, dataset)
    services.require_rows(rows, dataset)
    return services.compliance(rows, dataset)


@router.get(
    "/export.csv",
    response_class=Response,
    responses={200: {"content": {"text/csv": {}}}, **responses(404, 422)},
)
def read_export_csv(session: SessionDep, engine: EngineDep, dataset: DatasetQuery) -> Response:
    """One row per (scenario, planner config), as the report's ``scores.csv``."""
    rows = services.scores_of(session, engine, dataset)
    services.require_rows(rows, dataset)
    return Response(
        services.export_csv(rows),
        media_type="text/csv",
        headers={"Content-Disposition": f'attachment; filename="{dataset}-scores.csv"'},
    )


@router.get(
    "/export.parquet",
    response_class=Response,
    responses={200: {"content": {"application/vnd.apache.parquet": {}}}, **responses(404, 422)},
)
def read_export_parquet(session: SessionDep, engine: EngineDep, dataset: DatasetQuery) -> Response:
    """As ``export.csv``, in Parquet (schema metadata ``sidewalk`` says whether SYNTHETIC)."""
    rows = services.scores_of(session, engine, dataset)
    services.require_rows(rows, dataset)
    return Response(
        services.export_parquet(rows, dataset),
        media_type="application/vnd.apache.parquet",
        headers={"Content-Disposition": f'attachment; filename="{dataset}-scores.parquet"'},
    )
