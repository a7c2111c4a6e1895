"""A package that installs anywhere: the wheel built from this checkout, installed (not
editable) into a fresh virtual environment and run from elsewhere, migrates its database,
generates, ingests and evaluates, with nothing of the checkout on its path.

The wheel is built from a copy of the sources (so the checkout gets no build/ or egg-info)
through the sdist, as an index would build it, without build isolation: the build backend
comes from the dev extra instead of a download. The fresh environment gets the dependencies
of the running one through a .pth file, which puts them *after* its own site-packages: the
installed ``server`` comes first, and nothing is downloaded (torch is large).
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
from alembic.script import ScriptDirectory

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
# What the sdist is made of; a file that pyproject.toml or setup.py needs and that is missing
# here makes the build fail, loudly.
SOURCES = ("pyproject.toml", "setup.py", "README.md", "LICENSE", "server", "alembic")
MIGRATIONS_IN_WHEEL = "server/db/migrations"
# A warning from the build backend (SetuptoolsDeprecationWarning, "warning: ..." lines of
# build_py and friends): each is a deprecation or a file left out, so none is tolerated.
WARNING = re.compile(r"warning", re.IGNORECASE)


def _run(
    args: list[str | Path], cwd: Path, env: dict[str, str], what: str
) -> subprocess.CompletedProcess[str]:
    """Run a command to its end; a test failure showing its output when it fails."""
    proc = subprocess.run(
        [str(a) for a in args],
        cwd=cwd,
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    if proc.returncode != 0:
        pytest.fail(
            f"{what} exited {proc.returncode}:\n{proc.stdout[-4000:]}\n{proc.stderr[-4000:]}"
        )
    return proc


def _clean_env() -> dict[str, str]:
    """The environment without what would let the checkout leak in (PYTHONPATH) and without
    PYTHONDONTWRITEBYTECODE, which makes setuptools warn that it skips byte-compiling."""
    env = dict(os.environ)
    for name in ("PYTHONPATH", "PYTHONDONTWRITEBYTECODE", "PYTHONHOME", "VIRTUAL_ENV"):
        env.pop(name, None)
    return env


@pytest.fixture(scope="module")
def dist(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    """(the wheel, the build's output), built from a copy of the sources via the sdist."""
    if importlib.util.find_spec("build") is None:
        pytest.skip("the 'build' package (the dev extra: pip install -e '.[dev]') is absent")
    tmp = tmp_path_factory.mktemp("packaging")
    src = tmp / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in SOURCES:
        path = ROOT / name
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=ignore)
        else:
            shutil.copy2(path, src / name)
    out = tmp / "dist"
    proc = _run(
        [sys.executable, "-m", "build", "--no-isolation", "--outdir", out, src],
        cwd=tmp,
        env=_clean_env(),
        what="python -m build",
    )
    log = proc.stdout + proc.stderr
    wheels = sorted(out.glob("*.whl"))
    assert len(wheels) == 1, f"expected one wheel in {out}, found {wheels}\n{log}"
    assert len(list(out.glob("*.tar.gz"))) == 1, f"no sdist in {out}\n{log}"
    return wheels[0], log


def test_build_has_no_warnings(dist: tuple[Path, str]) -> None:
    _, log = dist
    warnings = [line for line in log.splitlines() if WARNING.search(line)]
    assert not warnings, "the build warned:\n" + "\n".join(warnings)


def test_wheel_carries_migrations_license_and_data(dist: tuple[Path, str]) -> None:
    wheel, _ = dist
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
        metadata_name = next(n for n in names if n.endswith(".dist-info/METADATA"))
        metadata = zf.read(metadata_name).decode()
    # Every revision of alembic/versions, whatever its name: new ones need no listing.
    revisions = sorted(p.name for p in (ROOT / "alembic" / "versions").glob("*.py"))
    assert revisions, "alembic/versions holds no migration"
    missing = [r for r in revisions if f"{MIGRATIONS_IN_WHEEL}/versions/{r}" not in names]
    assert not missing, f"migrations missing from {wheel.name}: {missing}"
    for name in ("env.py", "script.py.mako"):
        assert f"{MIGRATIONS_IN_WHEEL}/{name}" in names
    assert "server/data/robots.yaml" in names
    # The dashboard's build (server/web_dist/, where it has been built): every file of it but
    # scripts/web.sh's build stamp (.source-hash), which only says when to rebuild.
    web = (p for p in (ROOT / "server" / "web_dist").rglob("*") if not p.name.startswith("."))
    missing = [n for p in web if p.is_file() and (n := p.relative_to(ROOT).as_posix()) not in names]
    assert not missing, f"dashboard files missing from {wheel.name}: {missing}"
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names), sorted(names)
    assert "License-Expression: BSD-3-Clause" in metadata
    # A top-level alembic/ in site-packages would shadow the alembic library itself.
    stray = sorted(n for n in names if not n.startswith(("server/", "sidewalk_bench-")))
    assert not stray, f"files outside the server package: {stray}"


def _site_packages(python: Path) -> Path:
    out = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        capture_output=True,
        text=True,
        check=True,
    )
    return Path(out.stdout.strip())


def test_installed_wheel_migrates_generates_ingests_and_evaluates(
    dist: tuple[Path, str], home: Path, tmp_path: Path
) -> None:
    wheel, _ = dist
    venv = tmp_path / "venv"
    env = _clean_env()
    _run([sys.executable, "-m", "venv", "--without-pip", venv], tmp_path, env, "python -m venv")
    python = venv / "bin" / "python"
    deps = {sysconfig.get_paths()[k] for k in ("purelib", "platlib")}
    (_site_packages(python) / "_sidewalk_test_deps.pth").write_text(
        "".join(f"{p}\n" for p in sorted(deps))
    )
    _run(
        [sys.executable, "-m", "pip", "--python", python, "install", "--no-deps", wheel],
        tmp_path,
        env,
        "pip install (the wheel)",
    )
    # From a folder that is not the checkout, so '' on sys.path cannot find it either.
    cwd = tmp_path / "elsewhere"
    cwd.mkdir()
    where = _run(
        [
            python,
            "-c",
            "import json, server, server.db.migrate as m; "
            "print(json.dumps([server.__file__, str(m.script_dir())]))",
        ],
        cwd,
        env,
        "import server",
    )
    for path in json.loads(where.stdout):
        assert Path(path).resolve().is_relative_to(venv.resolve()), (
            f"{path} is not the installed copy in {venv}"
        )

    sidewalk = venv / "bin" / "sidewalk"
    _run([sidewalk, "db", "upgrade"], cwd, env, "sidewalk db upgrade")
    head = ScriptDirectory(str(ROOT / "alembic")).get_current_head()
    current = _run([sidewalk, "db", "current"], cwd, env, "sidewalk db current").stdout
    assert f"revision {head}" in current, current
    bags = home / "bags"
    _run(
        [sidewalk, "generate", bags, "--seconds", "20", "--no-camera"],
        cwd,
        env,
        "sidewalk generate",
    )
    ingested = _run(
        [sidewalk, "ingest", bags, "--dataset", "packaged", "--json"], cwd, env, "sidewalk ingest"
    ).stdout
    rows = [json.loads(line) for line in ingested.splitlines()]
    assert [r["status"] for r in rows] == ["ingested"], ingested
    assert rows[0]["scenarios"] > 0, ingested
    evaluated = _run(
        [sidewalk, "evaluate", "--dataset", "packaged", "--planners", "straight_line", "--json"],
        cwd,
        env,
        "sidewalk evaluate",
    ).stdout
    summary = json.loads(evaluated)
    assert [r["planner"] for r in summary["runs"]] == ["straight_line"]
    assert summary["runs"][0]["scored"] == rows[0]["scenarios"]
    # The bags are simulated: the result says so.
    assert summary["summary"][0]["synthetic"] is True
