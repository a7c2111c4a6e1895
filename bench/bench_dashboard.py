"""The review dashboard in Chromium: scenario page to drawn canvas, and j/k stepping rate.

OURS: the real dashboard (`sidewalk serve`, a subprocess, over a throwaway SIDEWALK_HOME with
one generated SYNTHETIC Jackal bag scored by straight_line and move_base), driven by
Playwright with Debian's Chromium. Page to canvas is the dashboard's own measure
`sw:page-to-canvas` (navigation start to the first draw of the scenario's canvas, read from
`performance`), one fresh page per scenario. Stepping opens a scenario from the move_base
failure queue and presses j, waiting for each scenario's `sw:canvas-drawn` mark before the
next press; the rate is steps / elapsed.

REFERENCE: a minimal static page on the same origin (served by Playwright's request routing,
so it shares the server, the browser and the network path): it fetches the same scene payload,
decodes the same LiDAR points and draws them with one fillRect each on a devicePixelRatio-sized
canvas, then marks; no framework, no layers, no prefetch. Its stepping fetches and draws the
next scenario of the same list on each j. ours / reference is what the app costs on top.

    .venv/bin/python bench/bench_dashboard.py [--n 15] [--steps 30] [--url URL --token T]
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx

ROOT = Path(__file__).resolve().parents[1]
SIDEWALK = Path(sys.executable).with_name("sidewalk")
CHROMIUM = (
    os.environ.get("SIDEWALK_TEST_CHROMIUM") or shutil.which("chromium") or "/usr/bin/chromium"
)
DATASET = "bench-dashboard"
REF_PATH = "/__bench_reference"

REFERENCE_HTML = """<!doctype html><meta charset="utf-8"><title>reference</title>
<canvas id="c" style="width:900px;height:560px"></canvas>
<script>
const ids = JSON.parse(new URLSearchParams(location.search).get('ids'));
const token = new URLSearchParams(location.search).get('token');
let at = 0;
async function show(i) {
  const id = ids[i];
  const headers = token ? {Authorization: `Bearer ${token}`} : {};
  const r = await fetch(`/api/v1/scenarios/${id}/scene`, {headers});
  const s = await r.json();
  const c = document.getElementById('c');
  const dpr = window.devicePixelRatio || 1;
  c.width = 900 * dpr; c.height = 560 * dpr;
  const ctx = c.getContext('2d');
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, 900, 560);
  if (s.lidar) {
    const bin = atob(s.lidar.xyz.b64);
    const bytes = new Uint8Array(bin.length);
    for (let k = 0; k < bin.length; k++) bytes[k] = bin.charCodeAt(k);
    const p = new Int16Array(bytes.buffer);
    ctx.fillStyle = '#0072B2';
    for (let k = 0; k < p.length; k += 3) {
      ctx.fillRect(450 + p[k] * 0.3, 280 - p[k + 1] * 0.3, 1.5, 1.5);
    }
  }
  performance.mark('ref:drawn', {detail: {scenario: id}});
}
window.addEventListener('keydown', (e) => {
  if (e.key === 'j' && at + 1 < ids.length) show(++at);
});
show(0);
</script>"""

DRAWN = (
    "([name, id]) => performance.getEntriesByName(name)"
    ".some(e => e.detail && e.detail.scenario === id)"
)


def start_server(home: Path, port: int) -> subprocess.Popen[bytes]:
    env = {**os.environ, "SIDEWALK_HOME": str(home), "SIDEWALK_JOBS_WORKERS": "1"}
    proc = subprocess.Popen(
        [str(SIDEWALK), "serve", "--host", "127.0.0.1", "--port", str(port)],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGKILL)
    raise SystemExit("sidewalk serve did not answer /healthz within 90 s")


def make_data(home: Path) -> None:
    from server.data.ingest import ingest_paths
    from server.db import migrate
    from server.db.engine import get_engine
    from server.eval.evaluate import PlannerSpec, evaluate
    from server.sim.generate import generate

    os.environ["SIDEWALK_HOME"] = str(home)
    migrate.upgrade()
    engine = get_engine()
    generate(
        home / "bags", robot="jackal", bags=1, seconds=90, seed=3, lidar_h_res_deg=2.0, camera=False
    )
    ingest_paths([home / "bags"], DATASET, engine=engine, home=home)
    evaluate(
        DATASET, [PlannerSpec("straight_line"), PlannerSpec("move_base")], engine=engine, home=home
    )


def median_ms(xs: list[float]) -> str:
    return f"{statistics.median(xs):7.1f} ms (min {min(xs):.1f}, max {max(xs):.1f}, n {len(xs)})"


def run(base: str, token: str | None, n: int, steps: int) -> None:
    from playwright.sync_api import sync_playwright

    headers = {"Authorization": f"Bearer {token}"} if token else {}
    queue = httpx.get(
        f"{base}/api/v1/review/queue",
        params={"planner": "move_base", "limit": max(n, steps + 1)},
        headers=headers,
        timeout=60,
    ).json()
    ids = [it["id"] for it in queue["data"]]
    dataset = queue["data"][0]["dataset"]
    if len(ids) < max(n, steps + 1):
        raise SystemExit(
            f"the move_base queue holds {len(ids)} scenarios; need {max(n, steps + 1)}"
        )
    scene = httpx.get(f"{base}/api/v1/scenarios/{ids[0]}/scene", headers=headers, timeout=60)
    n_points = (scene.json().get("lidar") or {}).get("n_points", 0)
    print(
        f"payload of scenario {ids[0]}: {len(scene.content) / 1e3:.0f} kB, {n_points} LiDAR points"
    )

    with sync_playwright() as p:
        browser = p.chromium.launch(
            executable_path=CHROMIUM, args=["--disable-gpu", "--disable-dev-shm-usage"]
        )

        def new_page() -> Any:
            ctx = browser.new_context(viewport={"width": 1400, "height": 1000})
            if token:
                ctx.add_init_script(f"sessionStorage.setItem('sidewalk.token', {token!r})")
            ctx.route(
                f"{base}{REF_PATH}*",
                lambda route: route.fulfill(
                    status=200, content_type="text/html", body=REFERENCE_HTML
                ),
            )
            return ctx.new_page()

        def ref_url(sids: list[int]) -> str:
            from urllib.parse import urlencode

            return f"{base}{REF_PATH}?" + urlencode({"ids": str(sids), "token": token or ""})

        # Warm the server and the browser's code caches once each, outside the timings.
        warm = new_page()
        warm.goto(f"{base}/scenarios/{ids[-1]}")
        warm.wait_for_function(DRAWN, arg=["sw:canvas-drawn", ids[-1]], timeout=60_000)
        warm.goto(ref_url([ids[-1]]))
        warm.wait_for_function(DRAWN, arg=["ref:drawn", ids[-1]], timeout=60_000)
        warm.context.close()

        ours: list[float] = []
        ref: list[float] = []
        for sid in ids[:n]:
            for kind in ("ours", "ref"):
                page = new_page()
                if kind == "ours":
                    page.goto(f"{base}/scenarios/{sid}")
                    page.wait_for_function(DRAWN, arg=["sw:canvas-drawn", sid], timeout=60_000)
                    ours.append(page.evaluate(
                        "id => performance.getEntriesByName('sw:page-to-canvas')"
                        ".find(e => e.detail.scenario === id).duration", sid))  # fmt: skip
                else:
                    page.goto(ref_url([sid]))
                    page.wait_for_function(DRAWN, arg=["ref:drawn", sid], timeout=60_000)
                    ref.append(page.evaluate(
                        "performance.getEntriesByName('ref:drawn')[0].startTime"))  # fmt: skip
                page.context.close()

        def stepping(kind: str) -> float:
            page = new_page()
            seq = ids[: steps + 1]
            if kind == "ours":
                from urllib.parse import urlencode

                lst = urlencode({"dataset": dataset, "planner": "move_base"})
                page.goto(f"{base}/scenarios/{seq[0]}?" + urlencode({"list": lst, "at": 0}))
                mark = "sw:canvas-drawn"
            else:
                page.goto(ref_url(seq))
                mark = "ref:drawn"
            page.wait_for_function(DRAWN, arg=[mark, seq[0]], timeout=60_000)
            page.wait_for_timeout(500)  # let ours prefetch as a reviewer's pause would
            t0 = time.perf_counter()
            for sid in seq[1:]:
                page.keyboard.press("j")
                page.wait_for_function(DRAWN, arg=[mark, sid], timeout=60_000, polling="raf")
            rate = steps / (time.perf_counter() - t0)
            page.context.close()
            return rate

        rate_ours = stepping("ours")
        rate_ref = stepping("ref")
        browser.close()

    mo, mr = statistics.median(ours), statistics.median(ref)
    print(f"page -> drawn canvas  ours      {median_ms(ours)}   (target <= 1000 ms)")
    print(f"                      reference {median_ms(ref)}")
    print(f"                      ours / reference = {mo / mr:.2f}")
    print(f"j/k stepping          ours      {rate_ours:6.1f} scenarios/s   (target >= 10/s)")
    print(f"                      reference {rate_ref:6.1f} scenarios/s")
    print(f"                      ours / reference = {rate_ours / rate_ref:.2f}")


def main() -> None:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--n", type=int, default=15, help="scenarios timed for page -> canvas")
    ap.add_argument("--steps", type=int, default=30, help="j presses timed")
    ap.add_argument("--url", help="an already running `sidewalk serve` (default: start one)")
    ap.add_argument("--token", help="a bearer token for --url (viewer is enough)")
    args = ap.parse_args()
    if not Path(CHROMIUM).is_file():
        raise SystemExit(f"no Chromium at {CHROMIUM}: apt-get install chromium")
    if args.url:
        run(args.url.rstrip("/"), args.token, args.n, args.steps)
        return
    r = subprocess.run(["bash", str(ROOT / "scripts" / "web.sh"), "build"], check=False,
                       env={**os.environ, "PYTHON": sys.executable})  # fmt: skip
    if r.returncode:
        raise SystemExit("scripts/web.sh build failed")
    from tests.utils.net import free_port

    with tempfile.TemporaryDirectory(prefix="bench-dashboard-") as tmp:
        home = Path(tmp)
        make_data(home)
        port = free_port()
        proc = start_server(home, port)
        try:
            run(f"http://127.0.0.1:{port}", None, args.n, args.steps)
        finally:
            os.killpg(proc.pid, signal.SIGTERM)
            proc.wait(timeout=30)


if __name__ == "__main__":
    main()
