"""Fixtures shared by the learning tests; import them into a test module to use them there:
``from tests.learn.fixtures import engine, learn_root, one_thread  # noqa: F401``."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
import torch

from tests.learn import drop_prepared, engine_on_copy, prepared_root


@pytest.fixture(scope="session")
def learn_root(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """The prepared campus + lab home, built once per session."""
    yield prepared_root(tmp_path_factory)
    drop_prepared()


@pytest.fixture
def engine(home: Path, learn_root: Path):  # noqa: ANN201 - overrides conftest's empty engine
    """The prepared data copied into this test's SIDEWALK_HOME."""
    return engine_on_copy(home, learn_root)


@pytest.fixture(autouse=True)
def one_thread() -> Iterator[None]:
    """Tiny networks run fastest (and reproducibly) on one thread."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)
