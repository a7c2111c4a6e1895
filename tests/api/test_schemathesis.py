"""Schemathesis over the whole OpenAPI schema, in process (ASGI, no network), as an admin.

Every operation the app has is generated from its schema (examples, coverage and fuzzing
phases, valid and invalid data) and every response is checked by all of schemathesis's checks:
no 5xx, status codes, content types, headers and bodies that match the schema, invalid data
rejected, auth enforced. The run is reproducible (fixed seed, derandomized, no example
database) and bounded (``MAX_EXAMPLES`` per operation for fuzzing, fewer where a request runs
planners): about 40 s on 2 cores. Each operation is a subtest, reported as
``test_api[METHOD /path]``; a failure prints a ``curl`` line that reproduces it against
``sidewalk serve`` with an admin token.
"""

from __future__ import annotations

import re
import secrets

import pytest
import schemathesis
from schemathesis import Case

from server.api.config import ApiSettings
from server.api.main import create_app

# An admin token schemathesis knows as the HTTPBearer credential, so its own auth checks
# (requests without it, or with a wrong one, must get 401) stay meaningful; `admin_token` stores
# it. Random per run: it is a credential, not generated data.
TOKEN = secrets.token_urlsafe(32)
SEED = 20261214
MAX_EXAMPLES = 50
SLOW_EXAMPLES = 10  # requests that run planners in the request: plan and bev.png

# Not loopback, so reads need a token too: the `ignored_auth` check then holds for every
# operation (on loopback, reads without a token are allowed by design). The job runner stays
# off: generated jobs are queued, listed and cancelled through the API, but no evaluation or
# ingest runs in background processes during the test.
APP = create_app(ApiSettings(host="0.0.0.0", run_jobs=False))
SPEC = APP.openapi()


def _literal_siblings(paths: list[str]) -> list[str]:
    """Literal paths that a templated path also matches (/annotations/tags and
    /annotations/{id})."""
    templated = [
        re.compile("^" + re.sub(r"\{[^}/]+\}", "[^/]+", p) + "$") for p in paths if "{" in p
    ]
    return [p for p in paths if "{" not in p and any(t.match(p) for t in templated)]


_PER_OPERATION = [
    {"include-path-regex": r"(/plan|/bev\.png)$", "generation": {"max-examples": SLOW_EXAMPLES}},
    # `positive_data_acceptance` (a schema-valid request must not get a 4xx other than 401, 403,
    # 404, 409, 429) is off only where the API has rules between fields that OpenAPI cannot
    # state, answered 422 by design:
    {
        "include-operation-id": [
            "scenarios-read_scenarios",  # hausdorff_min/_max and compliant need planner=
            "annotations-create_annotation",  # one target; t_start <= t_end <= the bag's length
            "annotations-update_annotation",  # at least one tag or a note once edited
            "planners-create_plan",  # `parameters` keys are those of the planner in the path
            "jobs-create_job",  # dataset and planner names must exist; params fit that planner
            "datasets-import_bags",  # the path must be a .bag or a folder of them in a data root
            # score filters need planner=, vs_hausdorff_* need vs_planner=, min <= max
            "review-read_queue",
            "review-read_sample",
            "review-read_sample_tally_csv",
        ],
        "checks": {"positive_data_acceptance": {"enabled": False}},
    },
]
_SIBLINGS = _literal_siblings(list(SPEC["paths"]))
if _SIBLINGS:
    # `unsupported_method` sends e.g. PATCH /annotations/tags and wants 405, but that path is
    # also /annotations/{id} with id "tags", which answers 422 (a non-integer id is a 422 by
    # contract, tests/api/test_datasets.py); same for /datasets/import beside /datasets/{id}.
    _PER_OPERATION.append(
        {"include-path": _SIBLINGS, "checks": {"unsupported_method": {"enabled": False}}}
    )

CONFIG = schemathesis.Config.from_dict(
    {
        "seed": SEED,
        "auth": {"openapi": {"HTTPBearer": {"bearer": TOKEN}}},
        "request-timeout": 30,
        "generation": {"max-examples": MAX_EXAMPLES, "deterministic": True, "database": "none"},
        "operations": _PER_OPERATION,
    }
)
schema = schemathesis.openapi.from_dict(SPEC, config=CONFIG)
schema.app = APP


@pytest.fixture(scope="module")
def admin_token(env) -> str:
    from sqlmodel import Session

    from server.db.models import ApiToken
    from server.usecases.tokens import hash_token

    with Session(env.engine) as session:
        session.add(ApiToken(name="schemathesis", role="admin", token_hash=hash_token(TOKEN)))
        session.commit()
    return TOKEN


@schema.parametrize()
def test_api(case: Case, admin_token) -> None:
    case.call_and_validate()


# What schemathesis found (and what its findings led to), pinned as plain tests that do not
# depend on the fuzzer reaching them.
@pytest.fixture(scope="module")
def client(env):
    from tests.api.conftest import make_client

    with make_client(run_jobs=False) as c:
        yield c


def _admin() -> dict[str, str]:
    return {"Authorization": f"Bearer {TOKEN}"}


BIG = 2**63  # past SQLite's INTEGER; 2**31 is past PostgreSQL's


@pytest.mark.parametrize(
    "url",
    [
        f"/datasets/{BIG}",
        f"/bags/{BIG}",
        f"/scenarios/{BIG}",
        f"/scenarios/{2**31}/bev.png",
        f"/annotations/{2**31}",
        f"/scenarios?bag_id={BIG}",
        f"/scenarios?offset={BIG}",
        f"/annotations?scenario_id={BIG}",
        f"/annotations?bag_id={2**31}",
        "/datasets/0",
    ],
)
def test_out_of_range_ids_are_422_not_500(client, admin_token, url) -> None:
    r = client.get(url)
    assert r.status_code == 422, r.text
    assert r.json()["error"]["code"] == "validation_error"


@pytest.mark.parametrize(
    ("url", "body"),
    [
        ("/annotations", {"scenario_id": BIG, "tags": ["other"]}),
        ("/annotations", {"bag_id": 2**31, "t_start": 0, "t_end": 1, "tags": ["other"]}),
        ("/planners/straight_line/plan", {"scenario_id": BIG}),
        ("/annotations", {"scenario_id": 1, "tags": [" "]}),
    ],
)
def test_out_of_range_bodies_are_422_not_500(client, admin_token, url, body) -> None:
    r = client.post(url, json=body, headers=_admin())
    assert r.status_code == 422, r.text


def test_405_allows_every_method_of_the_path(client, admin_token) -> None:
    for url, methods in [
        ("/annotations", {"GET", "POST"}),
        ("/annotations/1", {"GET", "PATCH", "DELETE"}),
        ("/annotations/tags", {"GET"}),
        ("http://testserver/healthz", {"GET"}),
    ]:
        r = client.put(url, headers=_admin())
        assert r.status_code == 405, (url, r.text)
        assert set(r.headers["allow"].split(", ")) == methods, url


def test_an_unreadable_body_is_a_documented_400(client, admin_token) -> None:
    r = client.post(
        "/annotations",
        content=b"\x1d\x80 not utf-8",
        headers={**_admin(), "Content-Type": "application/json"},
    )
    assert r.status_code == 400 and r.json()["error"]["code"] == "bad_request", r.text
    assert "400" in SPEC["paths"]["/api/v1/annotations"]["post"]["responses"]


def test_bev_layers_outside_the_pattern_are_422(client, admin_token) -> None:
    sid = client.get("/scenarios", headers=_admin()).json()["data"][0]["id"]
    r = client.get(f"/scenarios/{sid}/bev.png", params={"layers": "lidar,x"}, headers=_admin())
    assert r.status_code == 422, r.text
    r = client.get(
        f"/scenarios/{sid}/bev.png", params={"layers": " lidar , people"}, headers=_admin()
    )
    assert r.status_code == 200 and r.content.startswith(b"\x89PNG")


def test_exports_of_a_dataset_with_a_non_latin1_name(env, client, admin_token) -> None:
    """Headers are latin-1: the file name goes in ``filename*`` (RFC 6266)."""
    from sqlmodel import Session, select

    from server.db.models import Dataset

    def rename(old: str, new: str) -> None:
        with Session(env.engine) as s:
            ds = s.exec(select(Dataset).where(Dataset.name == old)).one()
            ds.name = new
            s.add(ds)
            s.commit()

    rename(env.dataset, "校园-demo")
    try:
        for ext in ("csv", "parquet"):
            r = client.get(
                f"/results/export.{ext}", params={"dataset": "校园-demo"}, headers=_admin()
            )
            assert r.status_code == 200, r.text
            cd = r.headers["content-disposition"]
            assert cd.startswith('attachment; filename="__-demo-scores.')
            assert f"filename*=UTF-8''%E6%A0%A1%E5%9B%AD-demo-scores.{ext}" in cd
    finally:
        rename("校园-demo", env.dataset)


@pytest.mark.parametrize(
    "url",
    [
        "/bags?dataset=a%00b",
        "/scenarios?label=a%00b",
        "/scenarios?dataset=a%00b",
        "/scenarios?robot=a%00b",
        "/scenarios?planner=a%00b",
        "/annotations?tag=a%00b",
        "/annotations?author=a%00b",
        "/results/cdf?dataset=a%00b",
    ],
)
def test_nul_in_text_is_422(client, admin_token, url) -> None:
    """PostgreSQL text cannot hold NUL: the driver refuses it (a 500 on PostgreSQL before)."""
    assert client.get(url, headers=_admin()).status_code == 422
    assert client.get("/planners/a%00b", headers=_admin()).status_code == 404  # no database


@pytest.mark.parametrize("body", [{"note": "a\x00b"}, {"tags": ["a\x00b"]}])
def test_nul_in_an_annotation_is_422(client, admin_token, body) -> None:
    sid = client.get("/scenarios", headers=_admin()).json()["data"][0]["id"]
    r = client.post("/annotations", json={"scenario_id": sid, **body}, headers=_admin())
    assert r.status_code == 422, r.text
