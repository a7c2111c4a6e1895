"""Scene payload (`GET /api/v1/scenarios/{id}/scene`) server time and size.

Data: one generated SYNTHETIC Jackal campus bag (made once in bench/out/scene/; simulated
VLP-16 at --h-res degrees), ingested into a throwaway SIDEWALK_HOME and scored by
straight_line and move_base, so every scenario's plans are stored (table scorepath).

(a) OURS, endpoint: the payload through the FastAPI app in process (fastapi TestClient),
    server time measured by an ASGI wrapper on the app's event loop (request in, last byte
    out), and the client's round trip:
    database rows, stored paths and Hausdorff pairs, the memory-mapped LiDAR window,
    quantisation and JSON. REFERENCE: a minimal FastAPI app in the same process whose endpoint
    returns the same bytes from memory, through the same client: the framework and transport
    floor, so OURS minus it is the server's own work.
(b) OURS, builder alone: `load_scene` + `payload_dict` + `payload_bytes` by direct calls,
    wall time and process CPU time (the latter barely moves when other processes load the
    machine; the wall times do, so the load average is printed with the verdict).
    REFERENCE: `json.dumps` of the same arrays as plain lists (what a naive endpoint would
    send), to show what the typed-array encoding saves.

Per scenario the median of --repeats requests is kept; the table gives the median and p90 of
those over the N scenarios (one process, one thread). The target is a median server time of
at most 20 ms.

    .venv/bin/python bench/bench_scene.py [--scenarios 30] [--repeats 5] [--h-res 2.0]
"""

from __future__ import annotations

import argparse
import gzip
import json
import os
import statistics
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from server_timing import ServerTimer

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "bench" / "out" / "scene"
TARGET_MS = 20.0


def timed(
    fn: Callable[[], Any], repeats: int, clock: Callable[[], float] = time.perf_counter
) -> float:
    """Median time of ``repeats`` calls on ``clock`` (wall by default), in ms."""
    ts = []
    for _ in range(repeats):
        t = clock()
        fn()
        ts.append((clock() - t) * 1e3)
    return statistics.median(ts)


def server_median(timer: ServerTimer, fn: Callable[[], Any], repeats: int) -> float:
    """Median server time of ``repeats`` requests made by ``fn``, in ms."""
    timer.times_ms.clear()
    for _ in range(repeats):
        fn()
    return statistics.median(timer.times_ms)


def p90(values: list[float]) -> float:
    return float(np.percentile(values, 90))


def naive_json(data: Any) -> bytes:
    """The same layers as plain JSON lists (no quantisation, no base64)."""
    return json.dumps(
        {
            "points": data.points_xyz_m.tolist(),
            "scan_offsets": data.scan_offsets.tolist(),
            "demo": data.demo_xy_m.tolist(),
            "paths": [p.path_xy_m.tolist() for p in data.plans if p.path_xy_m is not None],
        }
    ).encode()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenarios", type=int, default=30)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--h-res", type=float, default=2.0, help="simulated LiDAR azimuth step, deg")
    ap.add_argument("--seconds", type=float, default=90.0, help="length of the generated bag")
    args = ap.parse_args()

    bags = OUT / f"bags-{args.seconds:g}s-{args.h_res:g}deg"
    home = Path(tempfile.mkdtemp(prefix="bench-scene-"))
    os.environ["SIDEWALK_HOME"] = str(home)
    os.environ.pop("SIDEWALK_DATABASE_URL", None)

    from fastapi import FastAPI, Response
    from fastapi.testclient import TestClient
    from sqlmodel import Session, col, select

    from server.api.config import ApiSettings
    from server.api.main import create_app
    from server.data.ingest import ingest_paths
    from server.db import migrate
    from server.db.engine import get_engine
    from server.db.models import Scenario
    from server.eval.evaluate import PlannerSpec, evaluate
    from server.sim.generate import generate
    from server.viz.scene_payload import load_scene, payload_bytes, payload_dict

    if not bags.is_dir():
        print(f"generating {args.seconds:g} s of SYNTHETIC campus into {bags} ...", flush=True)
        generate(bags, seconds=args.seconds, seed=11, lidar_h_res_deg=args.h_res, camera=False)
    migrate.upgrade()
    engine = get_engine()
    ingest_paths([bags], "bench", engine=engine, home=home)
    evaluate(
        "bench", [PlannerSpec("straight_line"), PlannerSpec("move_base")], engine=engine, home=home
    )
    with Session(engine) as s:
        ids = list(s.exec(select(Scenario.id).order_by(col(Scenario.id))).all())
    pick = [ids[i] for i in np.linspace(0, len(ids) - 1, min(args.scenarios, len(ids))).astype(int)]

    app = create_app(ApiSettings(run_jobs=False))
    minimal = FastAPI()
    held: dict[str, bytes] = {}

    @minimal.get("/scene")
    def same_bytes() -> Response:
        return Response(content=held["body"], media_type="application/json")

    def url_for(kind: str, sid: int) -> str:
        return f"/api/v1/scenarios/{sid}/{kind}"

    rows: dict[str, list[float]] = {
        k: []
        for k in ("ours_server", "ref_server", "ours", "ref", "builder", "builder_cpu", "naive")
    }
    sizes, gz, naive_sizes, n_points = [], [], [], []
    ours_timer, ref_timer = ServerTimer(app), ServerTimer(minimal)
    with TestClient(ours_timer) as client, TestClient(ref_timer) as ref:
        client.get(f"/api/v1/scenarios/{pick[0]}/scene")  # warm-up: numba cache, memory maps
        for sid in pick:
            url = f"/api/v1/scenarios/{sid}/scene"
            r = client.get(url)
            assert r.status_code == 200, r.text
            held["body"] = r.content
            assert ref.get("/scene").content == r.content
            rows["ours_server"].append(
                server_median(ours_timer, lambda url=url: client.get(url), args.repeats)
            )
            rows["ref_server"].append(
                server_median(ref_timer, lambda: ref.get("/scene"), args.repeats)
            )
            rows["ours"].append(timed(lambda url=url: client.get(url), args.repeats))
            rows["ref"].append(timed(lambda: ref.get("/scene"), args.repeats))
            data = load_scene(engine, home, sid)
            rows["builder"].append(
                timed(
                    lambda sid=sid: payload_bytes(
                        payload_dict(load_scene(engine, home, sid), url_for=url_for)
                    ),
                    args.repeats,
                )
            )
            rows["builder_cpu"].append(
                timed(
                    lambda sid=sid: payload_bytes(
                        payload_dict(load_scene(engine, home, sid), url_for=url_for)
                    ),
                    args.repeats,
                    time.process_time,
                )
            )
            rows["naive"].append(timed(lambda data=data: naive_json(data), args.repeats))
            sizes.append(len(r.content))
            gz.append(len(gzip.compress(r.content, 6)))
            naive_sizes.append(len(naive_json(data)))
            n_points.append(r.json()["lidar"]["n_points"])

    med = {k: statistics.median(v) for k, v in rows.items()}
    print(
        f"\nscene payload, {len(pick)} scenarios of a SYNTHETIC campus bag "
        f"(VLP-16 at {args.h_res:g} deg: median {statistics.median(n_points):.0f} points in the "
        f"2 s window), 2 stored plans each; median of {args.repeats} per scenario\n"
    )
    print(f"{'':52s} {'median ms':>10s} {'p90 ms':>8s}")
    table = [
        ("OURS     server time, GET /api/v1/scenarios/{id}/scene", "ours_server"),
        ("REFERENCE server time, minimal FastAPI, same bytes", "ref_server"),
        ("OURS     round trip through TestClient", "ours"),
        ("REFERENCE round trip through TestClient", "ref"),
        ("OURS     builder alone (load_scene + JSON)", "builder"),
        ("OURS     builder alone, CPU time (load-independent)", "builder_cpu"),
        ("REFERENCE json.dumps of the raw arrays as lists", "naive"),
    ]
    for label, key in table:
        print(f"{label:52s} {med[key]:10.2f} {p90(rows[key]):8.2f}")
    print(
        f"\nserver time ratio OURS / REFERENCE {med['ours_server'] / med['ref_server']:.2f}x; "
        f"OURS minus the framework floor: {med['ours_server'] - med['ref_server']:.2f} ms"
    )
    print(
        f"payload size: median {statistics.median(sizes) / 1e3:.0f} kB "
        f"({statistics.median(gz) / 1e3:.0f} kB gzipped); the raw arrays as JSON lists: "
        f"{statistics.median(naive_sizes) / 1e3:.0f} kB"
    )
    verdict = "MET" if med["ours_server"] <= TARGET_MS else "NOT MET"
    print(
        f"target: median server time <= {TARGET_MS:.0f} ms: {verdict} "
        f"({med['ours_server']:.2f} ms; machine load average {os.getloadavg()[0]:.1f} "
        f"on {os.cpu_count()} CPUs)"
    )


if __name__ == "__main__":
    main()
