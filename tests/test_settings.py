"""The one settings object reads the environment."""

from __future__ import annotations

from pathlib import Path

import pytest

from server.settings import Settings


def test_defaults_and_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.chdir(tmp_path)
    for var in ("HOME", "DATABASE_URL", "API_HOST", "API_CORS_ORIGINS", "API_PORT"):
        monkeypatch.delenv(f"SIDEWALK_{var}", raising=False)
    s = Settings()
    assert s.home == tmp_path / ".sidewalk"
    assert s.db_url == f"sqlite:///{tmp_path / '.sidewalk' / 'sidewalk.db'}"
    assert s.api_host == "127.0.0.1" and s.api_cors_origins == []
    monkeypatch.setenv("SIDEWALK_HOME", "data")
    monkeypatch.setenv("SIDEWALK_DATABASE_URL", "postgres://u:p@127.0.0.1/sw")
    monkeypatch.setenv("SIDEWALK_API_CORS_ORIGINS", "http://a.example, http://b.example")
    monkeypatch.setenv("SIDEWALK_API_PORT", "9001")
    s = Settings()
    assert s.home == tmp_path / "data"  # relative to the working directory, made absolute
    assert s.db_url == "postgresql+psycopg://u:p@127.0.0.1/sw"
    assert s.api_cors_origins == ["http://a.example", "http://b.example"]
    assert s.api_port == 9001
    monkeypatch.setenv("SIDEWALK_API_CORS_ORIGINS", '["http://c.example"]')
    assert Settings().api_cors_origins == ["http://c.example"]


def test_bad_port_is_refused(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SIDEWALK_API_PORT", "70000")
    with pytest.raises(ValueError, match="api_port"):
        Settings()
