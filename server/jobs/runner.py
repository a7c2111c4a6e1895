"""The job runner: a thread in the API server that claims jobs and runs their use case
(``server.usecases.evaluation.evaluate_dataset``, ``server.usecases.ingest.ingest_paths``).

At most ``max_concurrent`` jobs run at once (each in its own thread, its planners in the
executor's processes); the others wait as ``queued``. Every few seconds the runner beats the
heartbeat of its jobs and picks up cancel requests written by any process. On a graceful
stop it hands its jobs back (``queued``); after a kill their heartbeat goes stale and the next
runner resumes them: scenarios already scored are skipped and a score is never stored twice.
"""

from __future__ import annotations

import logging
import os
import secrets
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import update
from sqlalchemy.engine import Engine
from sqlmodel import Session, col, select

from server.db.models import Job
from server.eval.evaluate import JOB_CHUNK
from server.jobs import store
from server.usecases.errors import Unavailable, UseCaseError

log = logging.getLogger("sidewalk.jobs")

MAX_ATTEMPTS = 3  # a job whose executor broke (a worker killed: Unavailable) is retried this often


@dataclass(frozen=True)
class RunnerConfig:
    max_concurrent: int = 1  # jobs at once
    workers: int = 1  # processes per job (1: in the runner's thread)
    scheduler: str | None = None  # Dask scheduler address instead of local processes
    stale_s: float = 15.0  # s without heartbeat before another runner takes a job over
    heartbeat_s: float = 2.0  # s between heartbeats and cancel checks
    poll_s: float = 0.5  # s between looks for new jobs
    chunk: int = JOB_CHUNK  # scenarios per work item


class _Stopped(Exception):
    pass


class JobRunner:
    """Claims and runs jobs until :meth:`stop`."""

    def __init__(self, engine: Engine, home: Path, config: RunnerConfig | None = None) -> None:
        self.engine = engine
        self.home = home
        self.config = config or RunnerConfig()
        self.id = f"{socket.gethostname()}:{os.getpid()}:{secrets.token_hex(3)}"
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._active: dict[int, threading.Thread] = {}
        self._cancel: dict[int, threading.Event] = {}
        self._thread: threading.Thread | None = None

    # ----------------------------------------------------------------- lifecycle
    def start(self) -> None:
        self._thread = threading.Thread(target=self._loop, name="sidewalk-jobs", daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 30.0) -> None:
        """Stop claiming, let running jobs stop between chunks, hand them back as queued."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout_s)
        for t in list(self._active.values()):
            t.join(timeout_s)

    def cancel(self, job_id: int) -> None:
        """Signal a job running here (the database flag reaches it anyway within a beat)."""
        with self._lock:
            ev = self._cancel.get(job_id)
        if ev is not None:
            ev.set()

    @property
    def active(self) -> list[int]:
        with self._lock:
            return sorted(self._active)

    # ----------------------------------------------------------------- the loop
    def _loop(self) -> None:
        last_beat = 0.0
        while not self._stop.is_set():
            try:
                self._reap()
                while len(self._active) < self.config.max_concurrent and not self._stop.is_set():
                    job_id = store.claim_next(self.engine, self.id, self.config.stale_s)
                    if job_id is None:
                        break
                    self._launch(job_id)
                if time.monotonic() - last_beat >= self.config.heartbeat_s:
                    self._beat()
                    last_beat = time.monotonic()
            except Exception:  # the database may be briefly unavailable; keep the runner alive
                log.exception("job runner loop")
            self._stop.wait(self.config.poll_s)

    def _reap(self) -> None:
        with self._lock:
            for job_id, t in list(self._active.items()):
                if not t.is_alive():
                    del self._active[job_id]
                    self._cancel.pop(job_id, None)

    def _launch(self, job_id: int) -> None:
        ev = threading.Event()
        t = threading.Thread(target=self._run, args=(job_id, ev), name=f"job-{job_id}", daemon=True)
        with self._lock:
            self._active[job_id] = t
            self._cancel[job_id] = ev
        t.start()

    def _beat(self) -> None:
        ids = self.active
        if not ids:
            return
        with Session(self.engine) as session:
            session.execute(
                update(Job)
                .where(col(Job.id).in_(ids), col(Job.runner) == self.id)
                .values(heartbeat_at=store.now())
            )
            session.commit()
            flagged = session.exec(
                select(Job.id).where(col(Job.id).in_(ids), col(Job.cancel_requested))
            ).all()
        for job_id in flagged:
            assert job_id is not None  # a stored row's key
            self.cancel(int(job_id))

    # ----------------------------------------------------------------- one job
    def _set(self, job_id: int, **values: Any) -> None:
        with Session(self.engine) as session:
            session.execute(
                update(Job)
                .where(col(Job.id) == job_id, col(Job.runner) == self.id)
                .values(**values)
            )
            session.commit()

    def _run(self, job_id: int, cancel: threading.Event) -> None:
        with Session(self.engine) as session:
            job = session.get(Job, job_id)
            assert job is not None
            kind, params, attempts = job.kind, dict(job.params), job.attempts
            if job.cancel_requested:
                cancel.set()

        def should_stop() -> bool:
            return cancel.is_set() or self._stop.is_set()

        try:
            if cancel.is_set():
                raise _Stopped
            if kind == "evaluate":
                result = self._evaluate(job_id, params, should_stop)
            elif kind == "ingest":
                result = self._ingest(job_id, params, should_stop)
            else:
                raise store.JobError(f"unknown job kind '{kind}'")
            if not should_stop():
                self._set(job_id, status="done", finished_at=store.now(), **result)
                return
            raise _Stopped
        except _Stopped:
            if cancel.is_set():
                self._set(job_id, status="cancelled", finished_at=store.now())
            else:  # the server is stopping: hand the job back for the next runner
                self._set(job_id, status="queued", runner=None, heartbeat_at=None)
        except Unavailable as exc:
            log.warning("job %s: %s (attempt %s)", job_id, exc, attempts)
            with Session(self.engine) as session:
                row = session.get(Job, job_id)
                result = dict((row.result if row else None) or {})
            result["retries"] = [*result.get("retries", []), str(exc)]  # kept after success
            if attempts < MAX_ATTEMPTS:
                self._set(job_id, status="queued", runner=None, heartbeat_at=None, result=result)
            else:
                self._set(
                    job_id, status="failed", finished_at=store.now(), error=str(exc), result=result
                )
        except UseCaseError as exc:  # the request went stale (a dataset deleted...)
            log.warning("job %s: %s", job_id, exc)
            self._set(job_id, status="failed", finished_at=store.now(), error=exc.message)
        except Exception as exc:
            log.exception("job %s failed", job_id)
            self._set(
                job_id,
                status="failed",
                finished_at=store.now(),
                error=f"{type(exc).__name__}: {exc}",
            )

    def _evaluate(
        self, job_id: int, params: dict[str, Any], should_stop: Callable[[], bool]
    ) -> dict[str, Any]:
        from server.data.queries import dataset_id
        from server.eval.evaluate import PlannerSpec, count_scores
        from server.usecases.evaluation import evaluate_dataset

        specs = [
            PlannerSpec(p["name"], tuple(sorted((p.get("params") or {}).items())))
            for p in params["planners"]
        ]
        with Session(self.engine) as session:
            job = session.get(Job, job_id)
            assert job is not None
            pc_ids = [c["planner_config_id"] for c in (job.result or {}).get("planner_configs", [])]
            ds_id = dataset_id(session, params["dataset"])
            base = sum(count_scores(session, ds_id, i) for i in pc_ids)
        self._set(job_id, n_done=base, n_done_at_start=base, error=None)
        produced = 0

        def on_stored(n: int) -> None:
            nonlocal produced
            produced += n
            self._set(job_id, n_done=base + produced)

        run = evaluate_dataset(
            self.engine,
            params["dataset"],
            specs,
            jobs=self.config.workers,
            scheduler=self.config.scheduler,
            chunk=self.config.chunk,
            on_stored=on_stored,
            should_stop=should_stop,
            summarise=False,
            home=self.home,
        )
        with Session(self.engine) as session:
            job = session.get(Job, job_id)
            assert job is not None
            result = dict(job.result or {})
        result["outcomes"] = [
            {
                "planner": o.planner,
                "planner_config_id": o.planner_config_id,
                "n_scored": o.n_scored,
                "n_already": o.n_already,
                "elapsed_s": round(o.elapsed_s, 3),
            }
            for o in run.outcomes
        ]
        result["executor"] = run.executor
        return {"result": result}

    def _ingest(
        self, job_id: int, params: dict[str, Any], should_stop: Callable[[], bool]
    ) -> dict[str, Any]:
        from server.data.ingest import find_bags
        from server.usecases.ingest import IngestProgress, ingest_paths

        paths = [Path(p) for p in params["paths"]]
        outcomes: list[dict[str, Any]] = []
        self._set(job_id, n_done=0, n_done_at_start=0, n_total=len(find_bags(paths)))

        def on_progress(p: IngestProgress) -> None:
            o = p.outcome
            if o is None:
                return
            outcomes.append(
                {
                    "file": o.path.name,
                    "status": o.status,
                    "message": o.message or None,
                    "bag_id": o.bag_id,
                    "n_scenarios": o.n_scenarios,
                }
            )
            self._set(job_id, n_done=p.index + 1, result={"bags": outcomes})

        report = ingest_paths(
            self.engine,
            paths,
            params["dataset"],
            progress=on_progress,
            should_stop=should_stop,
            home=self.home,
        )
        for p in report.missing:  # removed since the job was queued
            outcomes.append(
                {
                    "file": p.name,
                    "status": "failed",
                    "message": f"{p}: no such file or folder",
                    "bag_id": None,
                    "n_scenarios": 0,
                }
            )
        failed = [o for o in outcomes if o["status"] == "failed"]
        values: dict[str, Any] = {"result": {"bags": outcomes}}
        if failed:
            values["error"] = f"{len(failed)} of {len(outcomes)} bags failed to ingest"
        return values
