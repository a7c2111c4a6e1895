"""Executors: a real Dask scheduler and workers over TCP on 127.0.0.1 give the same scores as
the local process pool and the inline executor; an unreachable cluster is a clear error."""

from __future__ import annotations

import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlmodel import Session, delete, select

from server.db.models import Score
from server.eval.evaluate import PlannerSpec, evaluate, store_scores
from server.eval.executors import DaskExecutor, ExecutorError, InlineExecutor, LocalExecutor
from tests.jobs.conftest import dataset, job_bags  # noqa: F401  (fixtures)
from tests.utils.net import free_port

DASK = Path(sys.executable).with_name("dask")
SPECS = [PlannerSpec("move_base"), PlannerSpec("move_base_social")]


@pytest.fixture(scope="module")
def cluster() -> Iterator[str]:
    """`dask scheduler` and two single-threaded `dask worker` processes, TCP on loopback."""
    if not DASK.exists():
        pytest.skip(f"the dask command is not installed at {DASK}")
    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    common = ["--no-dashboard"]
    procs = [
        subprocess.Popen(
            [str(DASK), "scheduler", "--host", "127.0.0.1", "--port", str(port), *common],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        procs.append(
            subprocess.Popen(
                [str(DASK), "worker", address, "--nworkers", "2", "--nthreads", "1", *common],
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        from distributed import Client

        deadline = time.monotonic() + 90
        with Client(address, timeout=60) as client:
            while len(client.scheduler_info()["workers"]) < 2:
                assert time.monotonic() < deadline, "dask workers did not register in 90 s"
                time.sleep(0.2)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(20)
            except subprocess.TimeoutExpired:
                p.kill()


def snapshot(engine) -> dict[tuple[int, int], tuple]:
    with Session(engine) as s:
        return {
            (r.planner_config_id, r.scenario_id): (r.hausdorff, r.frechet, r.ade, r.fde, r.n_path)
            for r in s.exec(select(Score)).all()
        }


def clear(engine) -> None:
    with Session(engine) as s:
        s.exec(delete(Score))  # type: ignore[call-overload]
        s.commit()


def test_dask_local_and_inline_give_identical_scores(engine, home, dataset, cluster) -> None:
    runs = {}
    for executor in (DaskExecutor(cluster), LocalExecutor(2), InlineExecutor()):
        try:
            outcomes = evaluate(
                dataset, SPECS, engine=engine, home=home, executor=executor, chunk=8
            )
        finally:
            executor.close()
        assert all(o.n_scored > 0 and not o.stopped for o in outcomes)
        runs[executor.name] = snapshot(engine)
        clear(engine)
    assert runs["dask"] == runs["local"] == runs["inline"]
    assert len(runs["dask"]) == sum(o.n_scored for o in outcomes)


def test_dask_job_can_stop_between_items(engine, home, dataset, cluster) -> None:
    calls = {"n": 0}

    def stop_after_two() -> bool:
        calls["n"] += 1
        return calls["n"] > 2

    [o] = evaluate(
        dataset,
        [PlannerSpec("straight_line")],
        engine=engine,
        home=home,
        executor=DaskExecutor(cluster),
        chunk=4,
        should_stop=stop_after_two,
    )
    assert o.stopped and 0 < o.n_scored < len(snapshot(engine)) + 100
    assert len(snapshot(engine)) == o.n_scored


def test_unreachable_scheduler_is_a_clear_error() -> None:
    address = f"tcp://127.0.0.1:{free_port()}"
    with pytest.raises(ExecutorError, match=f"cannot reach the Dask scheduler at {address}"):
        list(DaskExecutor(address, timeout_s=1).map_unordered(abs, [1], lambda: False))
    with pytest.raises(ValueError, match="tcp://host:8786"):
        DaskExecutor("127.0.0.1:8786")


def test_scores_are_written_once(engine, home, dataset) -> None:
    [o] = evaluate(dataset, [PlannerSpec("straight_line")], engine=engine, home=home)
    first = snapshot(engine)
    with Session(engine) as s:
        rows = s.exec(select(Score)).all()
        again = [
            {
                "scenario_id": r.scenario_id,
                "hausdorff": -1.0,
                "duration_s": 0.0,
                "n_path": 0,
            }
            for r in rows
        ]
    assert store_scores(engine, o.planner_config_id, again) == 0  # all already there
    assert snapshot(engine) == first  # and not overwritten
