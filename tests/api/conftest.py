"""One small generated (SYNTHETIC) bag, ingested and scored once per test module."""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from tests.conftest import _reset_caches, isolated_database


@dataclass
class Env:
    home: Path
    engine: object
    dataset: str


@pytest.fixture(scope="module")
def env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Env]:
    from server.data.ingest import ingest_paths
    from server.db import migrate
    from server.db.engine import get_engine
    from server.eval.evaluate import PlannerSpec, evaluate
    from server.sim.generate import generate

    tmp = tmp_path_factory.mktemp("api")
    home = tmp / "home"
    with pytest.MonkeyPatch.context() as mp, isolated_database(mp):
        mp.setenv("SIDEWALK_HOME", str(home))
        for var in ("HOST", "PORT", "CORS_ORIGINS", "MAX_BODY_BYTES"):
            mp.delenv(f"SIDEWALK_API_{var}", raising=False)
        _reset_caches()
        migrate.upgrade()
        engine = get_engine()
        bags = tmp / "bags"
        generate(
            bags, robot="jackal", bags=1, seconds=30, seed=5, lidar_h_res_deg=4.0, camera=False
        )
        outcomes = ingest_paths([bags], "sim", engine=engine, home=home)
        assert [o.status for o in outcomes] == ["ingested"]
        evaluate(
            "sim",
            [PlannerSpec("straight_line"), PlannerSpec("move_base")],
            engine=engine,
            home=home,
        )
        yield Env(home, engine, "sim")
    _reset_caches()


API_BASE = "http://testserver/api/v1"
HEALTHZ = "http://testserver/healthz"


def make_client(**settings: object) -> TestClient:
    from server.api.config import ApiSettings
    from server.api.main import create_app

    # The job runner only where a test asks for it: a queued job then stays queued.
    settings.setdefault("run_jobs", False)
    # Relative paths are API paths (/api/v1/...); /healthz is requested by its absolute URL.
    return TestClient(create_app(ApiSettings(**settings)), base_url=API_BASE)


@pytest.fixture(scope="module")
def client(env: Env) -> Iterator[TestClient]:
    with make_client() as c:
        yield c


@pytest.fixture(scope="module")
def tokens(env: Env) -> dict[str, str]:
    """One live token per role, plus a revoked one."""
    from sqlmodel import Session

    from server.usecases.tokens import create_token, revoke_token

    out = {}
    with Session(env.engine) as session:
        for role in ("viewer", "experimenter", "admin"):
            out[role] = create_token(session, name=f"{role}-{id(env)}", role=role)[1]
        out["revoked"] = create_token(session, name=f"revoked-{id(env)}", role="admin")[1]
        revoke_token(session, f"revoked-{id(env)}")
    return out


def auth(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


def assert_error(resp, status: int, code: str) -> dict:  # noqa: ANN001
    assert resp.status_code == status, resp.text
    body = resp.json()
    assert set(body) == {"error"}
    assert set(body["error"]) == {"code", "message", "detail"}
    assert body["error"]["code"] == code
    assert isinstance(body["error"]["message"], str) and body["error"]["message"]
    return body["error"]


def wait_for(client: TestClient, job_id: int, states: set[str], timeout_s: float = 120) -> dict:
    """The job once its status is one of ``states`` (polling GET /jobs/{id})."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        job = client.get(f"/jobs/{job_id}").json()
        if job["status"] in states:
            return job
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} still {job['status']} after {timeout_s} s: {job}")
