"""Shared fixtures: a few short synthetic bags generated once per test session."""

from __future__ import annotations

from pathlib import Path

import pytest

from server.sim.generate import generate


@pytest.fixture(scope="session")
def campus_jackal(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("campus_jackal")
    return generate(out, family="campus", robot="jackal", seconds=30.0, seed=2)[0]


@pytest.fixture(scope="session")
def lab_spot(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("lab_spot")
    return generate(out, family="lab", robot="spot", seconds=25.0, seed=1, camera=False)[0]
