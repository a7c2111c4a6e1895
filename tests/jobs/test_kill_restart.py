"""Kill -9 a real `sidewalk serve` (and its worker processes) in the middle of a job; the
restarted server resumes it: every scenario scored exactly once, nothing stored before the
kill lost or rewritten."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import httpx
import pytest
from sqlmodel import Session, select

from server.db.models import Job, Score
from tests.utils.net import free_port

SIDEWALK = Path(sys.executable).with_name("sidewalk")


def start_server(home: Path, port: int) -> subprocess.Popen:
    env = {
        **os.environ,
        "SIDEWALK_HOME": str(home),
        "SIDEWALK_JOBS_WORKERS": "2",
        "SIDEWALK_JOBS_STALE_S": "2",
    }
    proc = subprocess.Popen(
        [str(SIDEWALK), "serve", "--host", "127.0.0.1", "--port", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group: the kill takes the workers too
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"server exited: {proc.stderr.read().decode()[-2000:]}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    raise AssertionError("server did not answer /healthz within 60 s")


def stored(engine, pc_id: int) -> dict[int, tuple[int, float]]:
    """scenario id -> (score row id, hausdorff) for a planner config."""
    with Session(engine) as s:
        rows = s.exec(select(Score).where(Score.planner_config_id == pc_id)).all()
    by_scenario: dict[int, tuple[int, float]] = {}
    for r in rows:
        assert r.scenario_id not in by_scenario, f"scenario {r.scenario_id} stored twice"
        by_scenario[r.scenario_id] = (r.id, r.hausdorff)
    return by_scenario


@pytest.mark.skipif(not SIDEWALK.exists(), reason=f"console script {SIDEWALK} not installed")
def test_kill_and_restart_resumes_the_job(engine, home, dataset) -> None:
    from server.usecases.tokens import create_token

    with Session(engine) as s:
        token = create_token(s, name="killer", role="admin")[1]
    headers = {"Authorization": f"Bearer {token}"}
    port = free_port()
    base = f"http://127.0.0.1:{port}"
    proc = start_server(home, port)
    try:
        body = {"dataset": dataset, "planners": [{"name": "human_aware", "params": {}}]}
        r = httpx.post(f"{base}/api/v1/jobs", json=body, headers=headers, timeout=30)
        assert r.status_code == 202, r.text
        job_id = r.json()["id"]
        deadline = time.monotonic() + 120
        while True:
            job = httpx.get(f"{base}/api/v1/jobs/{job_id}", timeout=10).json()
            if job["n_done"] >= 4:
                break
            assert job["status"] in ("queued", "running"), job
            assert time.monotonic() < deadline, job
            time.sleep(0.05)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait(30)

    with Session(engine) as s:
        row = s.get(Job, job_id)
        assert row is not None
        pc_id = row.result["planner_configs"][0]["planner_config_id"]
        n_total = row.n_total
        assert row.status == "running" and row.attempts == 1
    before = stored(engine, pc_id)
    assert 4 <= len(before) < n_total, "the job should have been killed midway"

    proc = start_server(home, port)
    try:
        deadline = time.monotonic() + 300
        while True:
            job = httpx.get(f"{base}/api/v1/jobs/{job_id}", timeout=10).json()
            if job["status"] in ("done", "failed", "cancelled"):
                break
            assert time.monotonic() < deadline, job
            time.sleep(0.2)
        assert job["status"] == "done", job
        assert job["attempts"] == 2 and job["n_done"] == n_total
    finally:
        proc.send_signal(signal.SIGTERM)  # graceful this time
        # uvicorn shuts down cleanly, then re-raises the signal it caught.
        assert proc.wait(60) in (0, -signal.SIGTERM)
        assert b"Application shutdown complete" in proc.stderr.read()
    after = stored(engine, pc_id)
    assert len(after) == n_total
    # Nothing stored before the kill was lost or rewritten.
    assert {k: after[k] for k in before} == before
