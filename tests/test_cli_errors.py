"""User errors end as one ``error:`` line on stderr and exit code 1 or 2, never a traceback;
``--debug`` shows the traceback as well."""

from __future__ import annotations

from pathlib import Path

import pytest
from typer.testing import CliRunner

from server.cli import app
from tests.conftest import _reset_caches

runner = CliRunner()

# (case, arguments, environment, exit code, a part of the message). {tmp} is a temporary folder.
CASES = [
    (
        "missing path file",
        ["score", "--scenario", "1", "--path", "{tmp}/no-such.json"],
        {},
        2,
        "no-such.json: cannot read JSON",
    ),
    ("unknown dataset", ["evaluate", "--dataset", "nope"], {}, 2, "no dataset named 'nope'"),
    ("unknown scenario", ["plan", "--scenario", "99999"], {}, 2, "no scenario with id 99999"),
    ("unknown planner", ["plan", "--scenario", "1", "--planner", "warp"], {}, 2, "warp"),
    (
        "bad parameter",
        ["plan", "--scenario", "1", "--planner", "straight_line", "--set", "spacing_m=fast"],
        {},
        2,
        "cannot read 'fast' as float",
    ),
    ("unknown bag", ["playback", "--bag", "4242"], {}, 2, "no bag with id 4242"),
    ("report without data", ["report", "--dataset", "nope", "--out", "{tmp}/r"], {}, 2, "nope"),
    ("bad family", ["generate", "{tmp}/g", "--family", "moon"], {}, 2, "--family"),
    (
        "bad extrinsics",
        ["ingest", "{tmp}", "--dataset", "d", "--lidar-extrinsics", "1,2"],
        {},
        2,
        "--lidar-extrinsics",
    ),
    ("unknown token", ["token", "revoke", "--name", "nobody"], {}, 2, "no token named 'nobody'"),
    ("unknown revision", ["db", "upgrade", "zz99"], {}, 2, "zz99"),
    (
        "bad setting",
        ["scenarios", "--dataset", "d"],
        {"SIDEWALK_EPS_M": "-1"},
        2,
        "SIDEWALK_EPS_M",
    ),
    (
        "database down",
        ["scenarios", "--dataset", "d"],
        {"SIDEWALK_DATABASE_URL": "postgresql+psycopg://u:secret@127.0.0.1:1/sw"},
        1,
        "SIDEWALK_DATABASE_URL",
    ),
]


@pytest.fixture
def invoke(home: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):  # noqa: ANN201
    def run(args: list[str], env: dict[str, str], *extra: str):  # noqa: ANN202
        for key, value in env.items():
            monkeypatch.setenv(key, value)
        _reset_caches()
        argv = [*extra, *(a.replace("{tmp}", str(tmp_path)) for a in args)]
        return runner.invoke(app, argv, catch_exceptions=False)

    return run


@pytest.mark.parametrize(
    ("args", "env", "code", "part"),
    [c[1:] for c in CASES],
    ids=[c[0] for c in CASES],
)
def test_user_error_is_one_line_and_an_exit_code(invoke, args, env, code, part) -> None:
    res = invoke(args, env)
    assert res.exit_code == code, res.output
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("error: ") and part in lines[0], lines[0]
    assert "Traceback" not in res.output
    assert "secret" not in res.output  # a database password is never shown


@pytest.mark.parametrize(
    ("args", "env", "code"),
    [(c[1], c[2], c[3]) for c in CASES if c[0] in ("unknown dataset", "database down")],
    ids=["unknown dataset", "database down"],
)
def test_debug_adds_the_traceback(invoke, args, env, code) -> None:
    res = invoke(args, env, "--debug")
    assert res.exit_code == code, res.output
    assert "Traceback (most recent call last)" in res.stderr
    assert res.stderr.strip().splitlines()[-1].startswith("error: ")


def test_a_bug_is_not_hidden(invoke, monkeypatch: pytest.MonkeyPatch) -> None:
    """Only user errors are mapped: anything else keeps its traceback (the test sees it)."""

    def broken(*_args: object, **_kwargs: object) -> None:
        raise ZeroDivisionError("a bug")

    monkeypatch.setattr("server.usecases.planning.list_planners", broken)
    with pytest.raises(ZeroDivisionError):
        invoke(["planners", "--json"], {})
