"""Batch jobs: queue, read, cancel and claim them; what a client sees (done, rate, ETA).

A job is a use case (an evaluation, an ingest) queued for the runner (``server.jobs.runner``)
instead of run now; the API's ``/jobs`` and ``/datasets/import`` call these functions.
Claiming is a compare-and-set ``UPDATE … WHERE status …`` so two servers on one database
never run the same job, and a job whose runner stopped heart-beating (killed) is taken over.
"""

from __future__ import annotations

from collections.abc import Sequence
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any

from sqlalchemy import or_, update
from sqlalchemy.engine import Engine
from sqlmodel import Session, col, func, select

from server.data.queries import dataset_id
from server.db.models import JOB_FINAL_STATES, Bag, Dataset, Job
from server.eval.evaluate import PlannerSpec, count_scenarios, count_scores, planner_config_row
from server.usecases.errors import Busy, Conflict, Forbidden, InvalidInput, NotFound


class JobError(InvalidInput):
    """A job request that cannot be accepted (unknown dataset, nothing to do...)."""


class QueueFullError(Busy):
    """Too many jobs are waiting already."""


class JobStateError(Conflict):
    """The job is in a state that does not allow the operation (cancel a finished job)."""


def now() -> datetime:
    return datetime.now(UTC)


def _aware(t: datetime | None) -> datetime | None:
    # SQLite hands datetimes back naive; they were written in UTC.
    if t is None or t.tzinfo is not None:
        return t
    return t.replace(tzinfo=UTC)


def _check_queue(session: Session, max_queued: int) -> None:
    n = session.exec(select(func.count(col(Job.id))).where(Job.status == "queued")).one()
    if n >= max_queued:
        msg = f"{n} jobs are already queued (SIDEWALK_JOBS_MAX_QUEUED={max_queued}); retry later"
        raise QueueFullError(msg)


def create_evaluate_job(
    session: Session,
    dataset: str,
    planners: Sequence[PlannerSpec],
    *,
    created_by: str | None,
    max_queued: int,
) -> Job:
    """Queue an evaluation of ``dataset`` with ``planners``, each built now so a bad name or
    parameter is refused before anything is queued (``JobError`` naming ``planners.K``)."""
    from server.usecases.planning import build_spec

    if not planners:
        raise JobError("planners is empty: name at least one (see GET /planners)")
    try:
        ds_id = dataset_id(session, dataset)
    except LookupError as exc:
        raise JobError(str(exc)) from exc
    configs, pins = [], []
    for k, spec in enumerate(planners):
        try:
            built = build_spec(spec, loc=("body", "planners", k, "params"))
            pin: dict[str, str] = {}
            if hasattr(built, "checkpoint_info"):  # bc / hybrid: see server.learn.checkpoints
                from server.learn.checkpoints import bind_to_dataset, pinned_params

                # the dataset's newest checkpoint when none is named, pinned to its content so
                # the job scores the planner configs it reports even if a retrain comes first
                built = bind_to_dataset(built, session, ds_id)
                pin = pinned_params(built)
            configs.append(built.config)
            pins.append(pin)
        except NotFound as exc:
            raise JobError(
                f"planners.{k}.name: {exc}",
                detail=[{"loc": ["body", "planners", k, "name"], "msg": "unknown planner"}],
            ) from exc
        except InvalidInput as exc:
            raise JobError(f"planners.{k}: {exc}", detail=exc.detail) from exc
    n_scen = count_scenarios(session, ds_id)
    if n_scen == 0:
        raise JobError(f"dataset '{dataset}' has no scenarios to evaluate")
    _check_queue(session, max_queued)
    rows = [planner_config_row(session, p.name, c) for p, c in zip(planners, configs, strict=True)]
    pc_ids = [r.id for r in rows]
    if len(set(pc_ids)) != len(pc_ids):
        raise JobError("two planners of this job have the same name and parameters")
    done = sum(count_scores(session, ds_id, int(i)) for i in pc_ids if i is not None)
    job = Job(
        kind="evaluate",
        params={
            "dataset": dataset,
            "planners": [
                {"name": p.name, "params": {**dict(p.overrides), **pin}}
                for p, pin in zip(planners, pins, strict=True)
            ],
        },
        n_total=n_scen * len(planners),
        n_done=done,
        result={
            "planner_configs": [
                {"planner": r.planner, "planner_config_id": r.id, "config_hash": r.config_hash}
                for r in rows
            ]
        },
        created_by=created_by,
    )
    session.add(job)
    session.commit()
    session.refresh(job)
    return job


def create_ingest_job(
    session: Session,
    paths: Sequence[Path],
    dataset: str,
    *,
    created_by: str | None,
    max_queued: int,
) -> Job:
    """Queue the ingest of the bags under ``paths`` (already checked to be inside the roots)."""
    from server.data.ingest import find_bags

    bags = find_bags(list(paths))
    if not bags:
        shown = ", ".join(str(p) for p in paths)
        raise JobError(f"no .bag files under {shown}")
    if not dataset.strip():
        raise JobError("dataset name is empty")
    _check_queue(session, max_queued)
    job = Job(
        kind="ingest",
        params={"dataset": dataset, "paths": [str(p) for p in paths]},
        n_total=len(bags),
        created_by=created_by,
    )
    session.add(job)
    session.commit()
    session.refresh(job)
    return job


def create_import_job(
    session: Session,
    raw_path: str,
    dataset: str,
    *,
    roots: Sequence[Path],
    created_by: str | None,
    max_queued: int,
) -> Job:
    """Queue the ingest of a bag or folder of bags from inside a data root.

    The path is resolved (``..`` collapsed, symlinks followed) before it is checked: anything
    outside the roots is ``Forbidden`` whether or not it exists.
    """
    from server.data.roots import OutsideRootsError, resolve_under_roots

    try:
        path = resolve_under_roots(raw_path, roots)
    except OutsideRootsError as exc:
        raise Forbidden(f"path: {exc}", code="outside_data_roots") from exc
    except FileNotFoundError as exc:
        raise NotFound(f"path: {exc}") from exc
    except ValueError as exc:
        raise JobError(f"path: {exc}") from exc
    if path.is_file() and path.suffix != ".bag":
        raise JobError(f"path: '{raw_path}' is not a .bag file or a folder")
    return create_ingest_job(session, [path], dataset, created_by=created_by, max_queued=max_queued)


def get_job(session: Session, job_id: int) -> Job:
    job = session.get(Job, job_id)
    if job is None:
        raise NotFound(f"no job {job_id}")
    return job


def list_jobs(
    session: Session,
    *,
    status: str | None = None,
    kind: str | None = None,
    limit: int = 50,
    offset: int = 0,
) -> tuple[list[Job], int]:
    """Jobs newest first, and the total count before paging."""
    q = select(Job)
    n = select(func.count(col(Job.id)))
    if status:
        q, n = q.where(Job.status == status), n.where(Job.status == status)
    if kind:
        q, n = q.where(Job.kind == kind), n.where(Job.kind == kind)
    rows = session.exec(q.order_by(col(Job.id).desc()).offset(offset).limit(limit)).all()
    return list(rows), int(session.exec(n).one())


def request_cancel(session: Session, job_id: int) -> Job:
    """Cancel: a queued job at once; a running one as soon as its runner sees the flag."""
    job = get_job(session, job_id)
    if job.status in JOB_FINAL_STATES:
        raise JobStateError(f"job {job_id} is already {job.status}")
    job.cancel_requested = True
    if job.status == "queued":
        job.status = "cancelled"
        job.finished_at = now()
    else:
        job.status = "cancelling"
    session.add(job)
    session.commit()
    session.refresh(job)
    return job


def claim_next(engine: Engine, runner: str, stale_s: float) -> int | None:
    """Atomically take the oldest runnable job (queued, or orphaned by a dead runner)."""
    t = now()
    stale = t - timedelta(seconds=stale_s)
    orphaned = (col(Job.status).in_(("running", "cancelling"))) & or_(
        col(Job.heartbeat_at).is_(None), col(Job.heartbeat_at) < stale
    )
    runnable = or_(col(Job.status) == "queued", orphaned)
    with Session(engine) as session:
        ids = session.exec(select(Job.id).where(runnable).order_by(col(Job.id)).limit(5)).all()
        for job_id in ids:
            res = session.exec(
                update(Job)
                .where(col(Job.id) == job_id, runnable)
                .values(
                    status="running",
                    runner=runner,
                    heartbeat_at=t,
                    started_at=t,
                    attempts=Job.attempts + 1,
                )
            )
            session.commit()
            if res.rowcount == 1:
                assert job_id is not None  # a stored row's key
                return int(job_id)
    return None


def job_synthetic(session: Session, job: Job) -> bool:
    """True when the job's dataset holds SYNTHETIC bags."""
    name = job.params.get("dataset")
    q = select(func.count(col(Bag.id))).join(Dataset).where(Dataset.name == name, Bag.synthetic)
    return bool(session.exec(q).one())


def job_view(job: Job, *, synthetic: bool, at: datetime | None = None) -> dict[str, Any]:
    """What a client sees: the row plus fraction, rate (units/s) and ETA (s)."""
    at = at or now()
    started = _aware(job.started_at)
    finished = _aware(job.finished_at)
    rate = None
    if started is not None:
        elapsed = ((finished or at) - started).total_seconds()
        produced = job.n_done - job.n_done_at_start
        if elapsed > 0 and produced > 0:
            rate = produced / elapsed
    eta = None
    if job.status in ("running", "cancelling") and rate:
        eta = max(job.n_total - job.n_done, 0) / rate
    elif job.status == "done":
        eta = 0.0
    return {
        "id": job.id,
        "kind": job.kind,
        "status": job.status,
        "params": job.params,
        "n_total": job.n_total,
        "n_done": job.n_done,
        "fraction": (job.n_done / job.n_total) if job.n_total else 1.0,
        "rate_per_s": rate,
        "eta_s": eta,
        "attempts": job.attempts,
        "cancel_requested": job.cancel_requested,
        "error": job.error,
        "result": job.result,
        "created_by": job.created_by,
        "created_at": _aware(job.created_at),
        "started_at": started,
        "finished_at": finished,
        "heartbeat_at": _aware(job.heartbeat_at),
        "synthetic": synthetic,
    }


def view(session: Session, job_id: int) -> dict[str, Any]:
    """One job as a client sees it (``NotFound`` for an unknown id)."""
    job = get_job(session, job_id)
    return job_view(job, synthetic=job_synthetic(session, job))


def list_views(
    session: Session,
    *,
    status: str | None = None,
    kind: str | None = None,
    limit: int = 50,
    offset: int = 0,
) -> tuple[list[dict[str, Any]], int]:
    """Jobs newest first as clients see them, and the total count before paging."""
    rows, count = list_jobs(session, status=status, kind=kind, limit=limit, offset=offset)
    return [job_view(j, synthetic=job_synthetic(session, j)) for j in rows], count


def job_results(session: Session, engine: Engine, job_id: int) -> dict[str, Any]:
    """The compliance table of an evaluate job's planner configurations over what is scored
    so far (complete once the job is ``done``)."""
    from server.eval.results import load_scores
    from server.usecases.reports import compliance

    job = get_job(session, job_id)
    if job.kind != "evaluate":
        raise JobError(f"job {job_id} is an {job.kind} job; it has no scores")
    pc_ids = [int(c["planner_config_id"]) for c in (job.result or {}).get("planner_configs", [])]
    dataset = job.params["dataset"]
    rows = load_scores(engine, dataset, pc_ids)
    if not rows:
        raise NotFound(f"job {job_id} has no scores yet (status {job.status})")
    return compliance(rows, dataset)
