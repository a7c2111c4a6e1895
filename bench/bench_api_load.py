"""REST API under load: N concurrent clients on 127.0.0.1 against the scenario list and
annotation writes; p50/p99 latency per endpoint, throughput, errors, and lost writes counted
back from the database.

OURS: the real server (`sidewalk serve`, a subprocess) over a throwaway SIDEWALK_HOME holding
one generated SYNTHETIC Jackal bag, ingested and scored with `straight_line`.
REFERENCE: a minimal FastAPI app (defined below) served the same way (`uvicorn.run` with its
defaults, a subprocess): GET /scenarios returns the very bytes our server returned for the
same query, held in memory; POST /annotations checks the bearer token, validates the same
body and appends it to a list. It is the framework's floor, so ours / reference is what the
database and our logic cost. Both endpoints in both apps are sync `def` routes (FastAPI runs
them in its thread pool), as ours are.

Each client is its own httpx.AsyncClient with one connection; all clients run in this process
on one asyncio loop, so the load generator shares the machine's cores with the server. Rounds
alternate ours / reference; latencies are pooled over rounds, throughput is the median of the
rounds. Writes are never retried: every non-2xx and every transport error is counted and
printed.

    .venv/bin/python bench/bench_api_load.py [--clients 50] [--seconds 15] [--rounds 2]
        [--requests N] [--write-fraction 0.2] [--keep]
"""

from __future__ import annotations

import argparse
import asyncio
import os
import random
import re
import secrets
import shutil
import socket
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pydantic import BaseModel

ROOT = Path(__file__).resolve().parents[1]
SIDEWALK = Path(sys.executable).with_name("sidewalk")
RUN = secrets.token_hex(3)  # unique names, so a persistent SIDEWALK_DATABASE_URL works too
DATASET = f"load-{RUN}"
TOKEN_NAME = f"bench-load-{RUN}"
API = "/api/v1"  # both servers answer the REST paths under the same prefix
TAGS = ["cuts_corner"]


# ----------------------------------------------------------------------------- reference app
class AnnotationIn(BaseModel):
    """The annotation body, as ours accepts it (validated, not checked against the database)."""

    scenario_id: int | None = None
    bag_id: int | None = None
    t_start: float | None = None
    t_end: float | None = None
    tags: list[str] = []
    note: str = ""


def reference_app(payload_file: Path, token: str) -> Any:
    """The framework's floor: fixed bytes for GET /scenarios, an in-memory list for POSTs."""
    from fastapi import FastAPI, Header, HTTPException, Query, Response

    body = payload_file.read_bytes()
    stored: list[dict[str, Any]] = []
    lock = threading.Lock()
    app = FastAPI()

    @app.get("/healthz")
    def healthz() -> dict[str, str]:
        return {"status": "ok"}

    @app.get(f"{API}/scenarios")
    def scenarios(dataset: str | None = None, limit: int = Query(50, ge=1, le=500)) -> Response:
        del dataset, limit  # parsed and validated like ours, then the stored answer
        return Response(content=body, media_type="application/json")

    @app.post(f"{API}/annotations", status_code=201)
    def create(a: AnnotationIn, authorization: str = Header("")) -> dict[str, Any]:
        if authorization != f"Bearer {token}":
            raise HTTPException(401, "bad token")
        with lock:
            row = {"id": len(stored) + 1, **a.model_dump(), "author": "bench"}
            stored.append(row)
        return row

    @app.get(f"{API}/annotations")
    def annotations(limit: int = 50) -> dict[str, Any]:
        with lock:
            return {"data": stored[-limit:][::-1], "count": len(stored)}

    @app.get("/_notes")
    def notes() -> list[str]:
        with lock:
            return [r["note"] for r in stored]

    return app


def serve_reference(port: int, payload_file: Path, token_file: Path) -> None:
    import uvicorn

    token = token_file.read_text().strip()
    uvicorn.run(reference_app(payload_file, token), host="127.0.0.1", port=port)


# ------------------------------------------------------------------------------------ setup
def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def backend_name(url: str) -> str:
    return re.sub(r"//([^:/@]+):[^@]*@", r"//\1:***@", url)


def prepare(home: Path, seconds: float) -> tuple[str, list[int], int, str]:
    """Generate, ingest and score one SYNTHETIC bag; return (db url, scenario ids, bag id,
    experimenter token)."""
    os.environ["SIDEWALK_HOME"] = str(home)
    from server.db.engine import get_engine
    from server.settings import get_settings

    get_settings.cache_clear()
    get_engine.cache_clear()
    from sqlmodel import Session, select

    from server.data.ingest import ingest_paths
    from server.db import migrate
    from server.db.models import Bag, Dataset, Scenario
    from server.eval.evaluate import PlannerSpec, evaluate
    from server.sim.generate import generate
    from server.usecases.tokens import create_token

    migrate.upgrade()
    engine = get_engine()
    bags = home / "bags"
    generate(
        bags, robot="jackal", bags=1, seconds=seconds, seed=7, lidar_h_res_deg=4.0, camera=False
    )
    outcomes = ingest_paths([bags], DATASET, engine=engine, home=home)
    assert [o.status for o in outcomes] == ["ingested"], outcomes
    evaluate(DATASET, [PlannerSpec("straight_line")], engine=engine, home=home)
    with Session(engine) as s:
        ds = s.exec(select(Dataset).where(Dataset.name == DATASET)).one()
        bag = s.exec(select(Bag).where(Bag.dataset_id == ds.id)).one()
        bag_id = int(bag.id)  # type: ignore[arg-type]
        ids = list(s.exec(select(Scenario.id).where(Scenario.bag_id == bag_id)).all())
        _row, token = create_token(s, name=TOKEN_NAME, role="experimenter")
    return get_settings().db_url, ids, bag_id, token


def start(cmd: list[str], env: dict[str, str], log: Path, port: int) -> subprocess.Popen:
    import httpx

    fh = log.open("wb")
    proc = subprocess.Popen(cmd, env=env, stdout=fh, stderr=subprocess.STDOUT, cwd=ROOT)
    deadline = time.monotonic() + 90
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"server exited ({proc.returncode}); log:\n{log.read_text()}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=2).status_code == 200:
                return proc
        except httpx.HTTPError:
            pass
        time.sleep(0.2)
    proc.terminate()
    raise SystemExit(f"server on port {port} not healthy in 90 s; log:\n{log.read_text()}")


def stop(proc: subprocess.Popen) -> None:
    proc.terminate()
    try:
        proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()


# ------------------------------------------------------------------------------------- load
@dataclass
class Round:
    lat: dict[str, list[float]] = field(default_factory=lambda: {"GET": [], "POST": []})
    errors: list[tuple[str, int | str, str]] = field(default_factory=list)
    acked_notes: list[str] = field(default_factory=list)
    n: int = 0
    elapsed: float = 0.0
    server_cpu_s: float = 0.0  # user + system CPU of the server process during the round


async def run_round(
    base: str,
    tag: str,
    *,
    clients: int,
    seconds: float | None,
    requests: int | None,
    write_fraction: float,
    scenario_ids: list[int],
    token: str,
    seed: int,
) -> Round:
    import httpx

    out = Round()
    get_url = f"{API}/scenarios?dataset={DATASET}&limit=50"
    headers = {"Authorization": f"Bearer {token}"}
    per_client = None if requests is None else -(-requests // clients)
    start_evt = asyncio.Event()
    t_end = 0.0

    async def client(c: int) -> None:
        rng = random.Random(seed * 1000 + c)
        limits = httpx.Limits(max_connections=1, max_keepalive_connections=1)
        timeout = httpx.Timeout(120.0)
        async with httpx.AsyncClient(base_url=base, limits=limits, timeout=timeout) as http:
            await http.get("/healthz")  # open the connection before the clock starts
            await start_evt.wait()
            i = 0
            while (per_client is None and time.perf_counter() < t_end) or (
                per_client is not None and i < per_client
            ):
                write = rng.random() < write_fraction
                note = f"bench {tag} {c} {i}"
                t0 = time.perf_counter()
                try:
                    if write:
                        body = {"scenario_id": rng.choice(scenario_ids), "tags": TAGS, "note": note}
                        r = await http.post(f"{API}/annotations", json=body, headers=headers)
                    else:
                        r = await http.get(get_url)
                    dt = time.perf_counter() - t0
                    status: int | str = r.status_code
                    text = r.text[:300] if not 200 <= r.status_code < 300 else ""
                except httpx.HTTPError as exc:
                    dt = time.perf_counter() - t0
                    status, text = type(exc).__name__, str(exc)[:300]
                kind = "POST" if write else "GET"
                out.lat[kind].append(dt)
                out.n += 1
                if status == 201 and write:
                    out.acked_notes.append(note)
                elif not (isinstance(status, int) and 200 <= status < 300):
                    out.errors.append((kind, status, text))
                i += 1

    tasks = [asyncio.create_task(client(c)) for c in range(clients)]
    await asyncio.sleep(0.5)
    t0 = time.perf_counter()
    t_end = t0 + (seconds or 0.0)
    start_evt.set()
    await asyncio.gather(*tasks)
    out.elapsed = time.perf_counter() - t0
    return out


def cpu_s(proc: subprocess.Popen) -> float:
    """User + system CPU seconds the server process has used so far."""
    import psutil

    t = psutil.Process(proc.pid).cpu_times()
    return t.user + t.system


def pct(xs: list[float], q: float) -> float:
    import numpy as np

    return float(np.percentile(xs, q)) if xs else float("nan")


def count_back_ours(base: str, engine_url: str, tag_prefix: str) -> tuple[int, list[str]]:
    """(GET /annotations count, notes stored in the database) for this bench's token."""
    import httpx
    from sqlmodel import Session, col, select

    from server.db.engine import get_engine
    from server.db.models import Annotation

    url = f"{base}{API}/annotations?author={TOKEN_NAME}&limit=1"
    api_count = httpx.get(url, timeout=60).json()["count"]
    with Session(get_engine(engine_url)) as s:
        notes = list(
            s.exec(
                select(Annotation.note).where(
                    Annotation.author == TOKEN_NAME, col(Annotation.note).startswith(tag_prefix)
                )
            ).all()
        )
    return api_count, notes


def count_back_ref(base: str) -> tuple[int, list[str]]:
    import httpx

    api_count = httpx.get(f"{base}{API}/annotations?limit=1", timeout=60).json()["count"]
    return api_count, httpx.get(f"{base}/_notes", timeout=60).json()


def tracebacks(log: Path, limit: int = 3) -> list[str]:
    text = log.read_text(errors="replace")
    blocks = re.split(r"(?=^Traceback \(most recent call last\):)", text, flags=re.M)
    tbs = [b.strip() for b in blocks[1:]]
    return tbs[:limit]


# ------------------------------------------------------------------------------------- main
def main() -> None:
    fmt = argparse.RawDescriptionHelpFormatter
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=fmt)
    ap.add_argument("--clients", type=int, default=50, help="concurrent clients")
    ap.add_argument("--seconds", type=float, default=15.0, help="load duration per round")
    ap.add_argument(
        "--requests", type=int, default=None, help="total requests per round instead of --seconds"
    )
    ap.add_argument("--rounds", type=int, default=2, help="rounds per server, alternating")
    ap.add_argument("--write-fraction", type=float, default=0.2, help="share of POSTs")
    ap.add_argument("--bag-seconds", type=float, default=40.0, help="SYNTHETIC bag length")
    ap.add_argument("--keep", action="store_true", help="keep the temporary SIDEWALK_HOME")
    ap.add_argument(
        "--serve-reference",
        nargs=3,
        metavar=("PORT", "PAYLOAD", "TOKEN_FILE"),
        help=argparse.SUPPRESS,
    )
    args = ap.parse_args()
    if args.serve_reference:
        port, payload, token_file = args.serve_reference
        serve_reference(int(port), Path(payload), Path(token_file))
        return

    import httpx

    home = Path(tempfile.mkdtemp(prefix="sidewalk-load-"))
    procs: list[subprocess.Popen] = []
    try:
        t0 = time.perf_counter()
        db_url, ids, _bag_id, token = prepare(home, args.bag_seconds)
        backend = backend_name(db_url)
        print(
            f"SYNTHETIC data: 1 generated Jackal bag ({args.bag_seconds:.0f} s), {len(ids)} "
            f"scenarios scored with straight_line; setup {time.perf_counter() - t0:.1f} s"
        )
        source = "SIDEWALK_DATABASE_URL" if os.environ.get("SIDEWALK_DATABASE_URL") else "default"
        print(f"backend: {backend.split(':', 1)[0]} ({source}: {backend})")
        print(f"SIDEWALK_HOME={home}{' (kept)' if args.keep else ' (removed at the end)'}")
        if not db_url.startswith("sqlite"):
            print(f"dataset {DATASET} and token {TOKEN_NAME} stay in that database")

        env = {**os.environ, "SIDEWALK_HOME": str(home)}
        ours_port, ref_port = free_port(), free_port()
        ours_log, ref_log = home / "server-ours.log", home / "server-reference.log"
        procs.append(
            start(
                [str(SIDEWALK), "serve", "--host", "127.0.0.1", "--port", str(ours_port)],
                env,
                ours_log,
                ours_port,
            )
        )
        ours = f"http://127.0.0.1:{ours_port}"
        r = httpx.get(f"{ours}{API}/scenarios?dataset={DATASET}&limit=50", timeout=60)
        r.raise_for_status()
        payload = home / "scenarios-payload.json"
        payload.write_bytes(r.content)
        n_listed = len(r.json()["data"])
        token_file = home / "token"
        token_file.write_text(token)
        procs.append(
            start(
                [
                    sys.executable,
                    str(Path(__file__).resolve()),
                    "--serve-reference",
                    str(ref_port),
                    str(payload),
                    str(token_file),
                ],
                env,
                ref_log,
                ref_port,
            )
        )
        ref = f"http://127.0.0.1:{ref_port}"
        load = (
            f"{args.clients} clients, "
            + (f"{args.requests} requests" if args.requests else f"{args.seconds:g} s")
            + f" per round, {args.rounds} round(s) per server, write fraction "
            f"{args.write_fraction:g}"
        )
        print(
            f"GET /scenarios?dataset={DATASET}&limit=50 returns {n_listed} scenarios, "
            f"{len(r.content):,} bytes; {load}; {os.cpu_count()} CPUs\n"
        )

        results: dict[str, list[Round]] = {"ours": [], "reference": []}
        server_proc = {"ours": procs[0], "reference": procs[1]}
        for k in range(args.rounds):
            for name, base in (("ours", ours), ("reference", ref)):
                cpu0 = cpu_s(server_proc[name])
                rd = asyncio.run(
                    run_round(
                        base,
                        f"{name}-r{k}",
                        clients=args.clients,
                        seconds=args.seconds,
                        requests=args.requests,
                        write_fraction=args.write_fraction,
                        scenario_ids=ids,
                        token=token,
                        seed=k,
                    )
                )
                rd.server_cpu_s = cpu_s(server_proc[name]) - cpu0
                results[name].append(rd)
                print(
                    f"round {k + 1} {name:9s}: {rd.n:6d} requests in {rd.elapsed:5.1f} s = "
                    f"{rd.n / rd.elapsed:7.1f} req/s, server CPU "
                    f"{1e3 * rd.server_cpu_s / max(rd.n, 1):5.2f} ms/request, "
                    f"errors {len(rd.errors)}"
                )

        summary: dict[str, dict[str, float]] = {}
        lost: dict[str, tuple[int, int, int, int]] = {}
        for name, rounds in results.items():
            get_l = [x for rd in rounds for x in rd.lat["GET"]]
            post_l = [x for rd in rounds for x in rd.lat["POST"]]
            all_l = get_l + post_l
            summary[name] = {
                "rps": statistics.median(rd.n / rd.elapsed for rd in rounds),
                # Less moved by other processes than req/s: the server's own CPU per request.
                "cpu_ms": statistics.median(1e3 * rd.server_cpu_s / max(rd.n, 1) for rd in rounds),
                "get_p50": pct(get_l, 50),
                "get_p99": pct(get_l, 99),
                "post_p50": pct(post_l, 50),
                "post_p99": pct(post_l, 99),
                "all_p50": pct(all_l, 50),
                "all_p99": pct(all_l, 99),
                "n_get": len(get_l),
                "n_post": len(post_l),
                "errors": sum(len(rd.errors) for rd in rounds),
            }
            acked = [n for rd in rounds for n in rd.acked_notes]
            if name == "ours":
                api_count, stored = count_back_ours(ours, db_url, "bench ours-")
            else:
                api_count, stored = count_back_ref(ref)
            stored_c, acked_c = Counter(stored), Counter(acked)
            missing = sum((acked_c - stored_c).values())
            extra = sum((stored_c - acked_c).values())
            lost[name] = (len(acked), api_count, missing, extra)

        print("\n| figure | ours | reference | ours / reference |")
        print("|---|---:|---:|---:|")
        rows = [
            ("throughput, req/s (median of rounds)", "rps", 1.0, "{:.1f}"),
            ("server CPU per request, ms (median of rounds)", "cpu_ms", 1.0, "{:.2f}"),
            ("GET /scenarios p50, ms", "get_p50", 1e3, "{:.1f}"),
            ("GET /scenarios p99, ms", "get_p99", 1e3, "{:.1f}"),
            ("POST /annotations p50, ms", "post_p50", 1e3, "{:.1f}"),
            ("POST /annotations p99, ms", "post_p99", 1e3, "{:.1f}"),
            ("all requests p50, ms", "all_p50", 1e3, "{:.1f}"),
            ("all requests p99, ms", "all_p99", 1e3, "{:.1f}"),
        ]
        for label, key, scale, f in rows:
            o, rf = summary["ours"][key] * scale, summary["reference"][key] * scale
            ratio = o / rf if rf else float("nan")
            print(f"| {label} | {f.format(o)} | {f.format(rf)} | {ratio:.2f}x |")
        for name in ("ours", "reference"):
            s = summary[name]
            print(
                f"| {name}: requests GET / POST, errors | {s['n_get']:,} / {s['n_post']:,}, "
                f"{s['errors']} | | |"
            )
        load = os.getloadavg()
        print(
            f"\nload average {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} "
            "CPUs (the load generator runs on them too); reference CPU / ours CPU per request = "
            f"{summary['reference']['cpu_ms'] / summary['ours']['cpu_ms']:.2f}"
        )

        print()
        for name in ("ours", "reference"):
            acked, api_count, missing, extra = lost[name]
            where = (
                "GET /annotations count; notes read back from the database"
                if name == "ours"
                else "GET /annotations count; notes read back from the app's list"
            )
            print(
                f"{name}: {acked} POSTs answered 201, {api_count} stored ({where}); "
                f"acked but missing: {missing}, stored but not acked: {extra}"
            )
        print(f"lost writes: {lost['ours'][2]}")

        for name, rounds in results.items():
            errs = [e for rd in rounds for e in rd.errors]
            if errs:
                print(f"\n{name}: {len(errs)} errors")
                for (kind, status, text), n in Counter(errs).most_common(10):
                    print(f"  {n:5d} x {kind} -> {status}: {text}")
        for name, log in (("ours", ours_log), ("reference", ref_log)):
            tbs = tracebacks(log)
            if tbs:
                print(f"\n{name} server log has tracebacks ({log}); the first:\n{tbs[0]}")
        bad = lost["ours"][2] + lost["ours"][3] + summary["ours"]["errors"]
        if bad:
            sys.exit(1)
    finally:
        for p in procs:
            stop(p)
        if args.keep:
            print(f"\nkept {home}")
        else:
            shutil.rmtree(home, ignore_errors=True)


if __name__ == "__main__":
    main()
