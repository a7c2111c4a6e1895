"""``GET /scenarios`` builds its JSON from plain columns and skips the response model's
validation: its bytes must be those of the ORM rows through ``ScenariosPublic``, as before.

Data: the API tests' one generated SYNTHETIC bag, scored by straight_line and move_base; one
move_base score is set to inf here (a failed plan: hausdorff null).
"""

from __future__ import annotations

from typing import Any

import pytest
from fastapi.responses import JSONResponse
from sqlalchemy import update
from sqlmodel import Session, col, func, select

from server.api.models import ScenariosPublic
from server.db.models import Bag, Dataset, PlannerConfig, Scenario, ScenarioLabel, Score
from server.usecases.jsonable import finite
from server.usecases.scenarios import newest_config_id, scenario_dict


def _reference(session: Session, params: dict[str, Any]) -> dict[str, Any]:
    """The list as the ORM path built it: Scenario and Bag objects through scenario_dict."""
    q = (
        select(Scenario, Bag, Dataset.name)
        .join(Bag, col(Scenario.bag_id) == col(Bag.id))
        .join(Dataset, col(Bag.dataset_id) == col(Dataset.id))
    )
    if "dataset" in params:
        q = q.where(Dataset.name == params["dataset"])
    if "label" in params:
        q = q.where(
            col(Scenario.id).in_(
                select(ScenarioLabel.scenario_id).where(ScenarioLabel.label == params["label"])
            )
        )
    planner = params.get("planner")
    if planner is not None:
        pc_id = newest_config_id(session, planner)
        q = q.add_columns(col(Score.hausdorff)).join(  # type: ignore[assignment]
            Score,
            (col(Score.scenario_id) == Scenario.id) & (col(Score.planner_config_id) == pc_id),
        )
        if "hausdorff_min" in params:
            q = q.where(Score.hausdorff >= params["hausdorff_min"])
        if params.get("compliant") is False:
            q = q.where(Score.hausdorff > 1.0)
    total = session.exec(select(func.count()).select_from(q.subquery())).one()
    q = q.order_by(col(Bag.id), col(Scenario.k)).offset(params.get("offset", 0))
    q = q.limit(params.get("limit", 50))
    items = []
    for row in session.exec(q).all():
        d = scenario_dict(row[0], row[1], row[2])
        if planner is not None:
            d["hausdorff"] = finite(row[3])
        items.append(d)
    return {"data": items, "count": total}


@pytest.fixture(scope="module")
def failed_plan(env) -> int:  # noqa: ANN001
    """A move_base score set to inf; returns its scenario id."""
    with Session(env.engine) as s:
        pc = s.exec(select(PlannerConfig.id).where(PlannerConfig.planner == "move_base")).one()
        sid = s.exec(
            select(Score.scenario_id)
            .where(Score.planner_config_id == pc)
            .order_by(col(Score.scenario_id))
        ).first()
        s.execute(
            update(Score)
            .where(col(Score.scenario_id) == sid, col(Score.planner_config_id) == pc)
            .values(hausdorff=float("inf"))
        )
        s.commit()
    assert sid is not None
    return sid


@pytest.mark.parametrize(
    "params",
    [
        {"dataset": "sim"},
        {"dataset": "sim", "limit": 7, "offset": 3},
        {"limit": 500},
        {"dataset": "sim", "planner": "move_base", "limit": 500},
        {"dataset": "sim", "planner": "move_base", "compliant": False, "limit": 5},
        {"planner": "straight_line", "hausdorff_min": 0.5},
        {"dataset": "sim", "offset": 10_000},
    ],
)
def test_bytes_equal_the_response_model_path(
    client,  # noqa: ANN001
    env,  # noqa: ANN001
    failed_plan: int,
    params: dict[str, Any],
) -> None:
    r = client.get("/scenarios", params=params)
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "application/json"
    with Session(env.engine) as s:
        ref = _reference(s, params)
    encoded = JSONResponse(ScenariosPublic.model_validate(ref).model_dump(mode="json")).body
    assert r.content == encoded
    body = r.json()
    if params.get("planner") == "move_base" and "compliant" not in params:
        assert body["data"][0]["id"] == failed_plan and body["data"][0]["hausdorff"] is None


def test_a_label_filter_matches_the_reference(client, env) -> None:  # noqa: ANN001
    with Session(env.engine) as s:
        label = s.exec(select(ScenarioLabel.label).order_by(col(ScenarioLabel.label))).first()
        assert label is not None, "the generated campus bag carries situation labels"
        ref = _reference(s, {"label": label, "limit": 500})
    r = client.get("/scenarios", params={"label": label, "limit": 500})
    assert (
        r.content == JSONResponse(ScenariosPublic.model_validate(ref).model_dump(mode="json")).body
    )
