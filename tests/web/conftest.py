"""Browser tests of the dashboard: a real `sidewalk serve` on a free port over a small
generated (SYNTHETIC) dataset, driven by Playwright with Debian's Chromium.

The front end is built first (``scripts/web.sh build``: a no-op when server/web_dist is
current). Without a Chromium the tests skip, saying so, unless SIDEWALK_TEST_REQUIRE_BROWSER=1
(``.ci/run`` sets it, and installs Debian's ``chromium``). A failing test leaves a screenshot
and the page's HTML in ``test-results/web/`` (SIDEWALK_TEST_ARTIFACTS overrides the folder).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import httpx
import pytest

from tests.conftest import _reset_caches, isolated_database
from tests.utils.net import free_port

ROOT = Path(__file__).resolve().parents[2]
SIDEWALK = Path(sys.executable).with_name("sidewalk")
CHROMIUM = (
    os.environ.get("SIDEWALK_TEST_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
)
ARTIFACTS = Path(os.environ.get("SIDEWALK_TEST_ARTIFACTS", ROOT / "test-results" / "web"))
DATASET = "web"


def _require_browser() -> None:
    if Path(CHROMIUM).is_file():
        return
    msg = f"no Chromium at {CHROMIUM}: apt-get install chromium (or set SIDEWALK_TEST_CHROMIUM)"
    if os.environ.get("SIDEWALK_TEST_REQUIRE_BROWSER") == "1":
        pytest.fail(msg)
    pytest.skip(msg)


@pytest.fixture(scope="session")
def browser_type_launch_args(browser_type_launch_args: dict[str, Any]) -> dict[str, Any]:
    """Debian's Chromium, not a Playwright download (none can be fetched here)."""
    _require_browser()
    return {
        **browser_type_launch_args,
        "executable_path": CHROMIUM,
        "args": ["--disable-gpu", "--disable-dev-shm-usage"],
    }


@pytest.fixture(scope="session")
def web_build() -> Path:
    """server/web_dist, built from web/ when its sources changed."""
    _require_browser()  # no build where no test can use it
    env = {**os.environ, "PYTHON": sys.executable}
    r = subprocess.run(
        ["bash", str(ROOT / "scripts" / "web.sh"), "build"],
        env=env,
        capture_output=True,
        text=True,
        check=False,
    )
    assert r.returncode == 0, (
        f"scripts/web.sh build failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    )
    dist = ROOT / "server" / "web_dist"
    assert (dist / "index.html").is_file()
    return dist


@dataclass
class Site:
    url: str
    engine: Any
    home: Path
    dataset: str
    tokens: dict[str, str]  # role -> token


def _start(home: Path, port: int, env_extra: dict[str, str]) -> subprocess.Popen[bytes]:
    env = {**os.environ, "SIDEWALK_HOME": str(home), **env_extra}
    proc = subprocess.Popen(
        [str(SIDEWALK), "serve", "--host", "127.0.0.1", "--port", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group: teardown stops the workers too
    )
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            assert proc.stderr is not None
            raise AssertionError(f"sidewalk serve exited: {proc.stderr.read().decode()[-3000:]}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    raise AssertionError("sidewalk serve did not answer /healthz within 90 s")


@pytest.fixture(scope="session")
def site(tmp_path_factory: pytest.TempPathFactory, web_build: Path) -> Iterator[Site]:
    """Two generated bags, scored by straight_line and move_base, behind a real server."""
    if not SIDEWALK.exists():
        pytest.skip(f"console script {SIDEWALK} not installed")
    from sqlmodel import Session

    from server.data.ingest import ingest_paths
    from server.db import migrate
    from server.db.engine import get_engine
    from server.eval.evaluate import PlannerSpec, evaluate
    from server.sim.generate import generate
    from server.usecases.tokens import create_token

    tmp = tmp_path_factory.mktemp("web")
    home = tmp / "home"
    with pytest.MonkeyPatch.context() as mp, isolated_database(mp) as db_url:
        mp.setenv("SIDEWALK_HOME", str(home))
        _reset_caches()
        migrate.upgrade()
        engine = get_engine()
        bags = tmp / "bags"
        generate(
            bags, robot="jackal", bags=2, seconds=60, seed=21, lidar_h_res_deg=4.0, camera=False
        )
        outcomes = ingest_paths([bags], DATASET, engine=engine, home=home)
        assert [o.status for o in outcomes] == ["ingested", "ingested"], outcomes
        evaluate(
            DATASET,
            [PlannerSpec("straight_line"), PlannerSpec("move_base")],
            engine=engine,
            home=home,
        )
        tokens = {}
        with Session(engine) as s:
            for role in ("viewer", "experimenter", "admin"):
                tokens[role] = create_token(s, name=f"web-{role}", role=role)[1]
        port = free_port()
        env = {"SIDEWALK_JOBS_WORKERS": "1"}
        if db_url:
            env["SIDEWALK_DATABASE_URL"] = db_url
        proc = _start(home, port, env)
        try:
            yield Site(f"http://127.0.0.1:{port}", engine, home, DATASET, tokens)
        finally:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
            engine.dispose()
    _reset_caches()


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo[None]) -> Iterator[None]:
    """Keep a screenshot and the HTML of a failing test's page."""
    outcome = yield
    report = outcome.get_result()
    if report.when != "call" or not report.failed:
        return
    page = getattr(item, "funcargs", {}).get("page")
    if page is None or page.is_closed():
        return
    ARTIFACTS.mkdir(parents=True, exist_ok=True)
    stem = "".join(c if c.isalnum() or c in "-_." else "_" for c in item.nodeid)
    try:
        page.screenshot(path=str(ARTIFACTS / f"{stem}.png"), full_page=True)
        (ARTIFACTS / f"{stem}.html").write_text(page.content(), encoding="utf-8")
        report.sections.append(("web artifacts", f"screenshot: {ARTIFACTS / stem}.png"))
    except Exception as exc:  # noqa: BLE001 — a failed capture must not hide the failure
        report.sections.append(("web artifacts", f"no screenshot: {exc}"))
