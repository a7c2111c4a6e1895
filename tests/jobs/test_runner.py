"""The job runner: cancel within seconds, hand back on stop, take over orphans, retry broken
pools, the concurrency limit; never a lost or duplicated score."""

from __future__ import annotations

import os
import signal
import time
from collections.abc import Callable
from datetime import timedelta
from pathlib import Path

import psutil
from sqlmodel import Session, col, func, select

from server.db.models import Job, Score
from server.eval.evaluate import PlannerSpec
from server.jobs import store
from server.jobs.runner import JobRunner, RunnerConfig


def make_job(engine, dataset: str, planner: str = "human_aware", params: dict | None = None) -> int:
    with Session(engine) as s:
        job = store.create_evaluate_job(
            s,
            dataset,
            [PlannerSpec(planner, tuple(sorted((params or {}).items())))],
            created_by="t",
            max_queued=10,
        )
        assert job.id is not None
        return job.id


def job(engine, job_id: int) -> Job:
    with Session(engine) as s:
        row = s.get(Job, job_id)
        assert row is not None
        return row


def until(cond: Callable[[], bool], timeout_s: float = 120, what: str = "condition") -> float:
    t0 = time.monotonic()
    while not cond():
        if time.monotonic() - t0 > timeout_s:
            raise AssertionError(f"{what} not reached in {timeout_s} s")
        time.sleep(0.05)
    return time.monotonic() - t0


def scores(engine, job_id: int) -> tuple[int, int]:
    pc_id = job(engine, job_id).result["planner_configs"][0]["planner_config_id"]
    with Session(engine) as s:
        q = select(func.count(col(Score.id)), func.count(func.distinct(Score.scenario_id)))
        return tuple(s.exec(q.where(Score.planner_config_id == pc_id)).one())


def runner(engine, home: Path, **kw) -> JobRunner:
    cfg = {"workers": 1, "chunk": 1, "stale_s": 2.0, "heartbeat_s": 0.3, "poll_s": 0.05, **kw}
    return JobRunner(engine, home, RunnerConfig(**cfg))


def test_cancel_stops_within_seconds_and_keeps_what_was_stored(engine, home, dataset) -> None:
    job_id = make_job(engine, dataset)
    r = runner(engine, home)
    r.start()
    try:
        until(lambda: job(engine, job_id).n_done >= 2, what="first scores")
        with Session(engine) as s:
            store.request_cancel(s, job_id)
        waited = until(lambda: job(engine, job_id).status == "cancelled", 10, "cancelled")
    finally:
        r.stop()
    row = job(engine, job_id)
    assert waited < 5, waited
    assert 2 <= row.n_done < row.n_total
    assert scores(engine, job_id) == (row.n_done, row.n_done)


def test_stop_hands_the_job_back_and_the_next_runner_finishes_it(engine, home, dataset) -> None:
    job_id = make_job(engine, dataset)
    first = runner(engine, home)
    first.start()
    until(lambda: job(engine, job_id).n_done >= 3, what="first scores")
    first.stop()
    row = job(engine, job_id)
    assert row.status == "queued" and row.runner is None and row.n_done < row.n_total
    before = row.n_done
    second = runner(engine, home)
    second.start()
    try:
        until(lambda: job(engine, job_id).status == "done", what="done")
    finally:
        second.stop()
    row = job(engine, job_id)
    assert row.attempts == 2 and row.n_done_at_start >= before
    assert row.n_done == row.n_total
    assert scores(engine, job_id) == (row.n_total, row.n_total)


def test_an_orphaned_job_is_taken_over_and_a_live_one_is_not(engine, home, dataset) -> None:
    orphan = make_job(engine, dataset, "straight_line", {"spacing_m": 0.1})
    alive = make_job(engine, dataset, "straight_line", {"spacing_m": 0.2})
    with Session(engine) as s:
        for job_id, age_s in ((orphan, 3600), (alive, 0)):
            row = s.get(Job, job_id)
            row.status, row.runner, row.attempts = "running", f"elsewhere:{job_id}", 1
            row.heartbeat_at = store.now() - timedelta(seconds=age_s)
            s.add(row)
        s.commit()
    r = runner(engine, home, stale_s=30.0)
    r.start()
    try:
        until(lambda: job(engine, orphan).status == "done", what="orphan done")
        time.sleep(1.0)
    finally:
        r.stop()
    assert job(engine, orphan).attempts == 2
    live = job(engine, alive)
    assert live.status == "running" and live.runner == f"elsewhere:{alive}"


def test_concurrency_limit(engine, home, dataset) -> None:
    ids = [make_job(engine, dataset, "straight_line", {"spacing_m": s}) for s in (0.11, 0.12, 0.13)]
    r = runner(engine, home, max_concurrent=1)
    seen = 0
    r.start()
    try:
        t0 = time.monotonic()
        while time.monotonic() - t0 < 120:
            with Session(engine) as s:
                states = s.exec(select(Job.status).where(col(Job.id).in_(ids))).all()
            seen = max(seen, sum(st == "running" for st in states))
            if all(st == "done" for st in states):
                break
            time.sleep(0.01)
    finally:
        r.stop()
    assert all(job(engine, i).status == "done" for i in ids)
    assert seen == 1


def test_a_killed_worker_process_is_retried_without_losing_scores(engine, home, dataset) -> None:
    job_id = make_job(engine, dataset)
    r = runner(engine, home, workers=2)
    r.start()
    try:
        until(lambda: job(engine, job_id).n_done >= 2, what="first scores")
        me = psutil.Process()
        # The runner's thread makes the pool use a forkserver: our child is the fork server,
        # its children are the pool's workers (forked pools' workers are our children).
        workers = [g for c in me.children() for g in c.children()] or me.children()
        assert workers, "no worker processes found"
        os.kill(workers[0].pid, signal.SIGKILL)
        until(lambda: job(engine, job_id).status in ("done", "failed"), what="done")
    finally:
        r.stop()
    row = job(engine, job_id)
    assert row.status == "done", row.error
    assert row.attempts >= 2 and "worker process died" in row.result["retries"][0]
    assert scores(engine, job_id) == (row.n_total, row.n_total)
