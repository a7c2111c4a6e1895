"""Shared fixtures: an isolated SIDEWALK_HOME with a migrated database per test."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

SHARED_REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "real"
REAL_BAG = SHARED_REAL / "jackal_odom_robot_localization_test2.bag"


def _reset_caches() -> None:
    from server.db.engine import get_engine
    from server.settings import get_settings

    get_settings.cache_clear()
    get_engine.cache_clear()


@pytest.fixture
def home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """A fresh SIDEWALK_HOME (SQLite inside it) for one test."""
    h = tmp_path / "home"
    monkeypatch.setenv("SIDEWALK_HOME", str(h))
    monkeypatch.delenv("SIDEWALK_DATABASE_URL", raising=False)
    _reset_caches()
    yield h
    _reset_caches()


@pytest.fixture
def engine(home: Path):  # noqa: ANN201
    """The migrated engine of ``home``."""
    from server.db import migrate
    from server.db.engine import get_engine

    migrate.upgrade()
    return get_engine()


@pytest.fixture
def real_bag() -> Path:
    """The real Jackal bag from ../shared/data/real (skips where ../shared is absent)."""
    if not REAL_BAG.is_file():
        pytest.skip(
            f"real bag not available: {REAL_BAG} is absent (../shared is not beside this checkout)"
        )
    return REAL_BAG
