"""One generated home for the whole package (see tests/utils/scenes.py)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.utils.scenes import SceneEnv, scene_env


@pytest.fixture(scope="package")
def env(tmp_path_factory: pytest.TempPathFactory) -> Iterator[SceneEnv]:
    with scene_env(tmp_path_factory.mktemp("viz")) as e:
        yield e
