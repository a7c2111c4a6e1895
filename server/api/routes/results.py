from __future__ import annotations

from typing import Annotated, Any
from urllib.parse import quote

from fastapi import APIRouter, Query, Response

from server.api.deps import EngineDep
from server.api.errors import responses
from server.api.models import NO_NUL, CdfPublic, CompliancePublic
from server.usecases import overview, reports

router = APIRouter(prefix="/results", tags=["results"])

DatasetQuery = Annotated[
    str, Query(pattern=NO_NUL, description="dataset name", examples=["demo-campus"])
]
_CSV_EXAMPLE = (
    "scenario_id,bag,t_s,planner,planner_config_id,hausdorff,frechet,ade,fde,duration_s,tags,"
    "situations,synthetic\n"
    "42,A_Jackal_SimQuad_SimUnion_Sat_Nov_20_1.bag,22.5,move_base,2,0.385,0.412,0.121,0.0,"
    "0.0093,Against Traffic;Sidewalk,against_traffic,True\n"
)


def _csv(value: str | None) -> list[str]:
    return [v.strip() for v in (value or "").split(",") if v.strip()]


def _attachment(file_name: str) -> str:
    """A Content-Disposition for any dataset name: headers are latin-1, so the plain
    ``filename`` is an ASCII fallback and ``filename*`` (RFC 6266) carries the real name."""
    fallback = "".join(
        c if c.isascii() and c.isprintable() and c not in '"\\' else "_" for c in file_name
    )
    return f"attachment; filename=\"{fallback}\"; filename*=UTF-8''{quote(file_name, safe='')}"


@router.get(
    "/cdf", response_model=CdfPublic, summary="CDF of Hausdorff", responses=responses(404, 422)
)
def read_cdf(
    engine: EngineDep,
    dataset: DatasetQuery,
    planners: Annotated[
        str | None,
        Query(description="comma-separated planner names", examples=["move_base,straight_line"]),
    ] = None,
) -> Any:
    """The paper's curve: % of scenarios with Hausdorff <= each threshold, per planner config;
    404 for an unknown dataset or one without scores for these planners."""
    return overview.cdf_of(engine, dataset, _csv(planners))


@router.get(
    "/compliance",
    response_model=CompliancePublic,
    summary="Compliance summary",
    responses=responses(404, 422),
)
def read_compliance(engine: EngineDep, dataset: DatasetQuery) -> Any:
    """Per planner config: n, % <= ε, % > the deviation threshold (1 m and 3 m unless
    SIDEWALK_EPS_M / SIDEWALK_DEVIATION_M say otherwise), median, p90; per tag and situation."""
    return overview.compliance_of(engine, dataset)


@router.get(
    "/export.csv",
    response_class=Response,
    summary="Scores as CSV",
    responses={
        200: {
            "description": "one row per (scenario, planner config)",
            "content": {"text/csv": {"schema": {"type": "string"}, "example": _CSV_EXAMPLE}},
        },
        **responses(404, 422),
    },
)
def read_export_csv(engine: EngineDep, dataset: DatasetQuery) -> Response:
    """One row per (scenario, planner config), as the report's ``scores.csv``."""
    rows = reports.scores_of(engine, dataset)
    return Response(
        reports.export_csv(rows),
        media_type="text/csv",
        headers={"Content-Disposition": _attachment(f"{dataset}-scores.csv")},
    )


@router.get(
    "/export.parquet",
    response_class=Response,
    summary="Scores as Parquet",
    responses={
        200: {
            "description": "the columns of export.csv",
            "content": {
                "application/vnd.apache.parquet": {"schema": {"type": "string", "format": "binary"}}
            },
        },
        **responses(404, 422),
    },
)
def read_export_parquet(engine: EngineDep, dataset: DatasetQuery) -> Response:
    """As ``export.csv``, in Parquet (schema metadata ``sidewalk`` says whether SYNTHETIC)."""
    rows = reports.scores_of(engine, dataset)
    return Response(
        reports.export_parquet(rows, dataset),
        media_type="application/vnd.apache.parquet",
        headers={"Content-Disposition": _attachment(f"{dataset}-scores.parquet")},
    )
