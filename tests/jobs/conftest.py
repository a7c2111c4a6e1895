"""A small generated (SYNTHETIC) bag, made once per session and ingested into each test's home."""

from __future__ import annotations

from pathlib import Path

import pytest

DATASET = "sim"


@pytest.fixture(scope="session")
def job_bags(tmp_path_factory: pytest.TempPathFactory) -> Path:
    from server.sim.generate import generate

    out = tmp_path_factory.mktemp("job-bags")
    generate(out, robot="jackal", bags=1, seconds=40, seed=11, lidar_h_res_deg=4.0, camera=False)
    return out


@pytest.fixture
def dataset(engine, home: Path, job_bags: Path) -> str:
    """The ``sim`` dataset ingested into this test's database."""
    from server.data.ingest import ingest_paths

    [outcome] = ingest_paths([job_bags], DATASET, engine=engine, home=home)
    assert outcome.status == "ingested", outcome.message
    return DATASET
