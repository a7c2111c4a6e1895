"""Screenshots of the dashboard's pages, taken by Chromium, not by hand: docs/screenshots/*.png.

Starts ``sidewalk serve`` over a SIDEWALK_HOME on a free loopback port, signs in through the
sign-in page with an admin token made for the run (revoked at the end), opens each page of
``SHOTS``, waits until it shows its data (the canvas' performance mark, the 3-D scene's nodes,
a table) and saves a 256-colour PNG of the viewport, so each file stays commit-sized.

    make demo   # then Ctrl-C once it serves; its data is ./.sidewalk
    .venv/bin/python scripts/screenshots.py                      # over ./.sidewalk
    .venv/bin/python scripts/screenshots.py --quick              # a small generated dataset
    .venv/bin/python scripts/screenshots.py --home DIR --dataset NAME --only overview,jobs

--quick generates two 60 s SYNTHETIC bags into a temporary home (or --home), ingests and scores
them, and queues one evaluation job that has nothing left to run, so the jobs pages have a row.
A new page is one more ``Shot`` in ``SHOTS``: its name (the file name), its route and a wait.
"""

from __future__ import annotations

import argparse
import io
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import httpx
from PIL import Image
from playwright.sync_api import Page, expect, sync_playwright

ROOT = Path(__file__).resolve().parents[1]
QUICK = "quick"  # the dataset --quick makes
SIDEWALK = Path(sys.executable).with_name("sidewalk")
TIMEOUT_MS = 60_000
DRAWN = "id => performance.getEntriesByName('sw:canvas-drawn').some(e => e.detail.scenario === id)"
VIEWER_NODES = (
    "() => window.__viserMutable && window.__viserMutable.nodeRefFromName"
    " && '/demo' in window.__viserMutable.nodeRefFromName"
)


@dataclass(frozen=True)
class Config:
    home: Path | None  # SIDEWALK_HOME the server reads; None: a temporary folder (--quick)
    out: Path  # folder for the PNGs
    dataset: str | None  # None: the first dataset the API lists
    planner: str  # the planner whose failures the review and timeline pages show
    width_px: int
    height_px: int
    colours: int  # palette size of the saved PNG (2..256)
    chromium: str
    only: frozenset[str]  # shot names; empty: all


@dataclass(frozen=True)
class Ctx:
    """What the routes are built from: found through the API of the running server."""

    url: str
    dataset: str
    planner: str
    scenario_id: int  # the planner's worst scenario with a finite Hausdorff distance
    bag_id: int  # that scenario's bag
    job_id: int | None  # the newest job, if any


@dataclass(frozen=True)
class Shot:
    name: str  # docs/screenshots/<name>.png
    route: Callable[[Ctx], str | None]  # path and query; None: nothing to show (skipped)
    ready: Callable[[Page, Ctx], None]  # returns once the page shows its data
    full_page: bool = False  # the whole page, not just the viewport


def _visible(test_id: str) -> Callable[[Page, Ctx], None]:
    def ready(page: Page, _ctx: Ctx) -> None:
        expect(page.get_by_test_id(test_id).first).to_be_visible(timeout=TIMEOUT_MS)

    return ready


def _scenario(page: Page, ctx: Ctx) -> None:
    page.wait_for_function(DRAWN, arg=ctx.scenario_id, timeout=TIMEOUT_MS)
    expect(page.get_by_test_id("plan-row").first).to_be_visible(timeout=TIMEOUT_MS)


def _jobs(page: Page, _ctx: Ctx) -> None:
    """The list and the start form with its planner choices (a query of their own)."""
    expect(page.get_by_test_id("jobs-table")).to_be_visible(timeout=TIMEOUT_MS)
    form = page.get_by_role("form", name="Start an evaluation")
    expect(form.get_by_role("checkbox").first).to_be_visible(timeout=TIMEOUT_MS)


def _view3d(page: Page, _ctx: Ctx) -> None:
    frame_el = page.get_by_test_id("view3d-frame")
    expect(frame_el).to_be_visible(timeout=3 * TIMEOUT_MS)  # built on first request
    frame = frame_el.element_handle().content_frame()
    if frame is None:
        raise RuntimeError("the 3-D tab's iframe has no document")
    frame.wait_for_function(VIEWER_NODES, timeout=3 * TIMEOUT_MS)
    # viser warns of software WebGL, which is this headless capture's doing, not the page's.
    frame.add_style_tag(content=".mantine-Notifications-root { display: none !important; }")
    page.wait_for_timeout(3000)  # WebGL in software: let the first frames render


def _timeline(page: Page, ctx: Ctx) -> None:
    expect(page.get_by_test_id("scene-canvas")).to_have_attribute(
        "data-drawn-scenario", str(ctx.scenario_id), timeout=TIMEOUT_MS
    )
    expect(page.get_by_test_id("strips").locator("svg").first).to_be_visible(timeout=TIMEOUT_MS)


def _q(ctx: Ctx) -> str:
    return f"dataset={ctx.dataset}"


SHOTS: tuple[Shot, ...] = (
    Shot("overview", lambda c: f"/?{_q(c)}", _visible("planner-table"), full_page=True),
    Shot(
        "scenario-list",
        lambda c: f"/scenarios?{_q(c)}&planner={c.planner}",
        _visible("hausdorff"),
    ),
    Shot(
        "scenario-list-sample",
        lambda c: f"/scenarios?{_q(c)}&planner={c.planner}&outcome=deviation&sample=20&seed=1&i=0",
        _visible("tally"),
    ),
    Shot("scenario-review", lambda c: f"/scenarios/{c.scenario_id}", _scenario, full_page=True),
    Shot("scenario-3d", lambda c: f"/scenarios/{c.scenario_id}?tab=3d", _view3d),
    Shot(
        "bag-timeline",
        lambda c: f"/bags/{c.bag_id}?planner={c.planner}&s={c.scenario_id}",
        _timeline,
        full_page=True,
    ),
    Shot("jobs", lambda c: f"/jobs?{_q(c)}", _jobs),
    Shot(
        "job-detail",
        lambda c: None if c.job_id is None else f"/jobs/{c.job_id}",
        _visible("job-status"),
    ),
)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def sidewalk(home: Path, *args: str) -> str:
    """Run the CLI over ``home``; its stdout. A failure names the command and its stderr."""
    env = {**os.environ, "SIDEWALK_HOME": str(home)}
    r = subprocess.run([str(SIDEWALK), *args], env=env, capture_output=True, text=True, check=False)
    if r.returncode != 0:
        raise SystemExit(f"sidewalk {' '.join(args)} failed ({r.returncode}):\n{r.stderr[-3000:]}")
    return r.stdout


def make_quick_dataset(home: Path, planner: str) -> None:
    """Two short SYNTHETIC bags with camera frames, ingested into QUICK and scored. Re-running
    over the same home is cheap: unchanged bags are skipped, stored scores reused."""
    bags = home / "data" / QUICK
    print(f"a small dataset in {home}: generate, ingest, evaluate …", flush=True)
    if not any(bags.glob("*.bag")):  # generate refuses to overwrite; same seed, same bags
        sidewalk(home, "generate", str(bags), "--bags", "2", "--seconds", "60", "--seed", "21",
                 "--lidar-res-deg", "4")  # fmt: skip
    sidewalk(home, "ingest", str(bags), "--dataset", QUICK)
    planners = ",".join(dict.fromkeys(["straight_line", planner, "human_aware"]))
    sidewalk(home, "evaluate", "--dataset", QUICK, "--planners", planners)


@contextmanager
def serve(home: Path) -> Iterator[str]:
    """``sidewalk serve`` on a free loopback port until the block ends: its base URL."""
    port = free_port()
    env = {**os.environ, "SIDEWALK_HOME": str(home), "SIDEWALK_JOBS_WORKERS": "1"}
    proc = subprocess.Popen(
        [str(SIDEWALK), "serve", "--host", "127.0.0.1", "--port", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,  # its own process group: stopping it stops its job workers
    )
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 90
        while True:
            if proc.poll() is not None:
                assert proc.stderr is not None
                raise SystemExit(f"sidewalk serve exited:\n{proc.stderr.read().decode()[-3000:]}")
            try:
                if httpx.get(f"{url}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline:
                raise SystemExit(f"sidewalk serve did not answer {url}/healthz within 90 s")
            time.sleep(0.2)
        yield url
    finally:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def api(url: str, token: str, path: str, **params: Any) -> Any:
    r = httpx.get(f"{url}/api/v1{path}", params=params, timeout=120,
                  headers={"Authorization": f"Bearer {token}"})  # fmt: skip
    if r.status_code != 200:
        raise SystemExit(f"GET /api/v1{path} {params}: {r.status_code} {r.text[:500]}")
    return r.json()


def queue_finished_job(url: str, token: str, dataset: str) -> None:
    """An evaluation of a configuration already scored: it is done at once, costing nothing."""
    r = httpx.post(
        f"{url}/api/v1/jobs",
        json={"dataset": dataset, "planners": [{"name": "straight_line", "params": {}}]},
        headers={"Authorization": f"Bearer {token}"},
        timeout=60,
    )
    if r.status_code != 202:
        raise SystemExit(f"POST /api/v1/jobs: {r.status_code} {r.text[:500]}")
    job_id = r.json()["id"]
    deadline = time.monotonic() + 120
    while api(url, token, f"/jobs/{job_id}")["status"] not in ("done", "failed", "cancelled"):
        if time.monotonic() > deadline:
            raise SystemExit(f"job {job_id} did not finish within 120 s")
        time.sleep(0.5)


def context(url: str, token: str, dataset: str | None, planner: str) -> Ctx:
    datasets = [d["name"] for d in api(url, token, "/datasets")["data"]]
    if not datasets:
        raise SystemExit(f"{url} has no dataset: run `make demo` first, or pass --quick")
    name = dataset or datasets[0]
    if name not in datasets:
        raise SystemExit(f"--dataset {name!r}: not on the server (it has {', '.join(datasets)})")
    worst = api(url, token, "/review/queue", dataset=name, planner=planner, limit=50)["data"]
    if not worst:
        raise SystemExit(f"--planner {planner!r}: no scored scenario of {name!r}")
    # A finite distance: a failed plan (inf) has no path to look at.
    pick = next((w for w in worst if w["hausdorff"] is not None), worst[0])
    jobs = api(url, token, "/jobs", limit=1)["data"]
    return Ctx(url, name, planner, pick["id"], pick["bag_id"], jobs[0]["id"] if jobs else None)


def sign_in(page: Page, url: str, token: str) -> None:
    page.goto(f"{url}/sign-in")
    page.get_by_label("API token").fill(token)
    page.get_by_role("button", name="Sign in").click()
    expect(page.get_by_test_id("who")).to_contain_text("(admin)", timeout=TIMEOUT_MS)


def save_png(raw_png: bytes, path: Path, colours: int) -> int:
    """A palette PNG (median-cut, no dithering, so flat UI colours stay flat): its size."""
    image = Image.open(io.BytesIO(raw_png)).convert("RGB")
    image.quantize(colors=colours, method=Image.Quantize.MEDIANCUT, dither=Image.Dither.NONE).save(
        path, format="PNG", optimize=True
    )
    return path.stat().st_size


def take(cfg: Config, url: str, token: str) -> list[tuple[str, Path, int]]:
    ctx = context(url, token, cfg.dataset, cfg.planner)
    shots = [s for s in SHOTS if not cfg.only or s.name in cfg.only]
    cfg.out.mkdir(parents=True, exist_ok=True)
    saved: list[tuple[str, Path, int]] = []
    with sync_playwright() as pw:
        browser = pw.chromium.launch(
            executable_path=cfg.chromium,
            # Software WebGL for the 3-D tab: there is no GPU in a headless run.
            args=[
                "--disable-dev-shm-usage",
                "--use-angle=swiftshader",
                "--enable-unsafe-swiftshader",
            ],
        )
        page = browser.new_page(
            viewport={"width": cfg.width_px, "height": cfg.height_px}, device_scale_factor=1
        )
        sign_in(page, url, token)
        for shot in shots:
            route = shot.route(ctx)
            if route is None:
                print(f"  {shot.name}: skipped (nothing to show on this server)")
                continue
            page.goto(url + route)
            shot.ready(page, ctx)
            page.mouse.move(0, 0)  # no hover state in the picture
            path = cfg.out / f"{shot.name}.png"
            size = save_png(
                page.screenshot(type="png", full_page=shot.full_page), path, cfg.colours
            )
            print(f"  {shot.name}: {path.relative_to(ROOT) if path.is_relative_to(ROOT) else path}"
                  f" ({size / 1024:.0f} KiB)  {route}")  # fmt: skip
            saved.append((shot.name, path, size))
        browser.close()
    return saved


def build_web() -> None:
    env = {**os.environ, "PYTHON": sys.executable}
    r = subprocess.run(["bash", str(ROOT / "scripts" / "web.sh"), "build"], env=env, check=False)
    if r.returncode != 0:
        raise SystemExit("scripts/web.sh build failed (see above)")


def parse_args(argv: list[str] | None) -> tuple[Config, bool, bool]:
    """The run's configuration, whether to make the quick dataset, whether to skip the build."""
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument(
        "--home",
        type=Path,
        help="SIDEWALK_HOME (default ./.sidewalk; with --quick a temporary folder)",
    )
    p.add_argument(
        "--quick",
        action="store_true",
        help="generate, ingest and score a small SYNTHETIC dataset first",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=ROOT / "docs" / "screenshots",
        help="folder for the PNGs (default docs/screenshots)",
    )
    p.add_argument("--dataset", help="dataset to show (default: the first the API lists)")
    p.add_argument(
        "--planner",
        default="move_base",
        help="planner whose failures the review pages show (default move_base)",
    )
    p.add_argument(
        "--only", default="", help=f"comma-separated shots, of: {', '.join(s.name for s in SHOTS)}"
    )
    p.add_argument("--width", type=int, default=1280, help="viewport width, CSS px (default 1280)")
    p.add_argument("--height", type=int, default=800, help="viewport height, CSS px (default 800)")
    p.add_argument("--colours", type=int, default=256, help="PNG palette, 2..256 colours")
    p.add_argument(
        "--chromium",
        default=shutil.which("chromium") or "/usr/bin/chromium",
        help="Chromium executable (default: chromium on PATH)",
    )
    p.add_argument("--no-build", action="store_true", help="skip `scripts/web.sh build`")
    a = p.parse_args(argv)
    only = frozenset(x for x in a.only.split(",") if x)
    unknown = only - {s.name for s in SHOTS}
    if unknown:
        p.error(f"--only: no shot named {', '.join(sorted(unknown))}")
    if not 2 <= a.colours <= 256:
        p.error(f"--colours {a.colours}: must be 2..256")
    if not Path(a.chromium).is_file():
        p.error(f"--chromium {a.chromium}: no such file (apt-get install chromium)")
    if a.quick and a.dataset:
        p.error("--dataset: not with --quick (its dataset is named 'quick')")
    home: Path | None = a.home
    if home is None and not a.quick:
        home = ROOT / ".sidewalk"
    if home is not None and not a.quick and not home.is_dir():
        p.error(f"--home {home}: no such folder (run `make demo` first, or pass --quick)")
    cfg = Config(
        home=home, out=a.out, dataset=QUICK if a.quick else a.dataset, planner=a.planner,
        width_px=a.width, height_px=a.height, colours=a.colours, chromium=a.chromium, only=only,
    )  # fmt: skip
    return cfg, a.quick, a.no_build


def main(argv: list[str] | None = None) -> None:
    cfg, quick, no_build = parse_args(argv)
    if not no_build:
        build_web()
    with tempfile.TemporaryDirectory(prefix="sidewalk-shots-") as tmp:
        home = cfg.home or Path(tmp)
        if quick:
            make_quick_dataset(home, cfg.planner)
        name = time.strftime("screenshots-%Y%m%d-%H%M%S")  # token names are never reused
        token = sidewalk(home, "token", "create", "--name", name, "--role", "admin").split()[-1]
        try:
            with serve(home) as url:
                if quick:
                    queue_finished_job(url, token, QUICK)
                saved = take(replace(cfg, home=home), url, token)
        finally:
            sidewalk(home, "token", "revoke", "--name", name)
    total = sum(size for _, _, size in saved)
    print(f"{len(saved)} screenshots ({total / 1024:.0f} KiB) in {cfg.out}")


if __name__ == "__main__":
    main()
