"""Overview data (planner table, CDF, planner × tag/situation grid) for 10⁵ scored rows.

Data: SYNTHETIC benchmark rows, never real results: one dataset ``SYNTHETIC-bench-overview``
in a throwaway SIDEWALK_HOME (SQLite), --bags generated-looking bags (``synthetic`` true, SCAND
tags), their scenarios (situation labels), five planner configs (move_base twice, so the
``move_base#id`` labels appear) and one score per (scenario, config): --rows in all, random
log-normal Hausdorff distances with --failed of them ``inf`` (failed plans). Inserted directly
with SQLAlchemy Core: no bag, planner or metric is run.

OURS: the two requests the overview page makes, ``GET /api/v1/results/compliance`` (table
and grid) and ``GET /api/v1/results/cdf`` (the curves), through the FastAPI app in process
(fastapi TestClient); server time measured by an ASGI wrapper on the app's event loop
(request in, last byte out), median of --repeats; and their sum, the page's overview data.
Answers are kept until the scores change (``server.usecases.overview``), so the figures are
given twice: kept (every visit but the first after a change) and cold (the cache cleared
first, as a score write does; the two requests share one load of the columns).
REFERENCE (the floor): the same numbers computed by numpy from arrays already in memory
(no database, no JSON): per planner config the sorted distances, n, % <= ε, % > 3 m,
median, p90, the 201-point CDF and the per-tag and per-situation summaries. The old path
(every row loaded as a Python object, ``reports.compliance`` / ``reports.cdf_series``) is
timed once for comparison, and its output is checked equal to the endpoints'.

    .venv/bin/python bench/bench_overview.py [--rows 100000] [--bags 40] [--repeats 15]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray
from server_timing import ServerTimer

DATASET = "SYNTHETIC-bench-overview"
TARGET_MS = 100.0
TAGS = [
    "Sidewalk",
    "Against Traffic",
    "With Traffic",
    "Street Crossing",
    "Large Crowd",
    "Narrow Doorway",
    "Large Open Space",
    "Vehicle Interaction",
]
SITUATIONS = ["against_traffic", "crossing", "overtaking", "group", "doorway", "standing"]
# (planner, median Hausdorff in metres) per config; move_base twice: two configs of one planner.
CONFIGS = [
    ("move_base", 1.6),
    ("move_base", 1.3),
    ("straight_line", 2.4),
    ("bc", 1.1),
    ("hybrid", 0.9),
]


@dataclass(frozen=True)
class InMemory:
    """What was inserted, as arrays: the reference computes the overview from these."""

    config: NDArray[np.intp]  # (N,) index into CONFIGS
    hausdorff_m: NDArray[np.float64]  # (N,)
    tag_names: list[str]
    tags: NDArray[np.bool_]  # (N, len(tag_names)) the row's bag carries the tag
    situation_names: list[str]
    situations: NDArray[np.bool_]  # (N, len(situation_names))


def populate(engine: Any, *, rows: int, bags: int, failed: float, seed: int) -> InMemory:
    """Insert the SYNTHETIC dataset; returns what was inserted as arrays."""
    from sqlalchemy import insert

    from server.db.models import Bag, Dataset, PlannerConfig, Scenario, ScenarioLabel, Score

    rng = np.random.default_rng(seed)
    now = datetime.now(UTC)
    n_scen = rows // len(CONFIGS)
    per_bag = -(-n_scen // bags)
    with engine.begin() as conn:
        ds_id = conn.execute(
            insert(Dataset).values(name=DATASET, created_at=now).returning(Dataset.id)
        ).scalar_one()
        pc_ids = [
            conn.execute(
                insert(PlannerConfig)
                .values(
                    planner=p,
                    config_hash=f"synthetic-{i}",
                    config={"SYNTHETIC": True, "variant": i},
                    created_at=now,
                )
                .returning(PlannerConfig.id)
            ).scalar_one()
            for i, (p, _m) in enumerate(CONFIGS)
        ]
        scen_rows: list[dict[str, Any]] = []
        label_rows: list[tuple[int, list[str], list[str]]] = []
        for b in range(bags):
            tags = sorted(rng.choice(TAGS, size=int(rng.integers(1, 4)), replace=False).tolist())
            bag_id = conn.execute(
                insert(Bag)
                .values(
                    dataset_id=ds_id,
                    file_name=f"SYNTHETIC_bench_overview_{b:03d}.bag",
                    source_path=f"/nonexistent/SYNTHETIC_bench_overview_{b:03d}.bag",
                    sha256=f"{b:064x}",
                    size_bytes=0,
                    robot="jackal" if b % 2 else "spot",
                    has_lidar=True,
                    synthetic=True,
                    duration_s=per_bag * 0.5,
                    t0_ns=0,
                    n_odom=0,
                    n_scans=0,
                    arrays_dir=f"arrays/synthetic-{b}",
                    params_hash="synthetic",
                    ingest_params={"SYNTHETIC": True},
                    tags=tags,
                    warnings=[],
                    history_s=2.0,
                    goal_distance_m=10.0,
                    stride_s=0.5,
                    created_at=now,
                )
                .returning(Bag.id)
            ).scalar_one()
            for k in range(min(per_bag, n_scen - b * per_bag)):
                n_sit = int(rng.integers(0, 3))
                sits = rng.choice(SITUATIONS, size=n_sit, replace=False).tolist()
                scen_rows.append(
                    {
                        "bag_id": bag_id,
                        "k": k,
                        "t_s": 2.0 + 0.5 * k,
                        "t_ns": int((2.0 + 0.5 * k) * 1e9),
                        "odom_index": k,
                        "goal_index": k + 1,
                        "x_odom": 0.0,
                        "y_odom": 0.0,
                        "yaw_odom": 0.0,
                        "goal_x_odom": 10.0,
                        "goal_y_odom": 0.0,
                        "goal_x_robot": 10.0,
                        "goal_y_robot": 0.0,
                        "demo_length_m": 10.0,
                        "labels": tags + sorted(sits),
                    }
                )
                label_rows.append((bag_id, tags, sits))
        conn.execute(insert(Scenario), scen_rows)
        scen_ids = [
            r[0]
            for r in conn.execute(
                Scenario.__table__.select()  # type: ignore[attr-defined]
                .with_only_columns(Scenario.__table__.c.id)  # type: ignore[attr-defined]
                .order_by(Scenario.__table__.c.id)  # type: ignore[attr-defined]
            )
        ]
        conn.execute(
            insert(ScenarioLabel),
            [
                {"scenario_id": sid, "label": lab, "source": src}
                for sid, (_b, tags, sits) in zip(scen_ids, label_rows, strict=True)
                for lab, src in [(t, "tag") for t in tags] + [(s, "situation") for s in sits]
            ],
        )
        score_rows = []
        all_d = []
        for pc_id, (_p, median_m) in zip(pc_ids, CONFIGS, strict=True):
            d = rng.lognormal(np.log(median_m), 0.8, size=len(scen_ids))
            d[rng.random(len(scen_ids)) < failed] = np.inf
            all_d.append(d)
            score_rows += [
                {
                    "scenario_id": sid,
                    "planner_config_id": pc_id,
                    "hausdorff": float(h),
                    "frechet": None if np.isinf(h) else float(h) * 1.1,
                    "ade": None if np.isinf(h) else float(h) * 0.4,
                    "fde": None if np.isinf(h) else float(h) * 0.2,
                    "status": "failed" if np.isinf(h) else "ok",
                    "reason": "SYNTHETIC failure" if np.isinf(h) else "",
                    "duration_s": 0.01,
                    "n_path": 0 if np.isinf(h) else 20,
                    "created_at": now,
                }
                for sid, h in zip(scen_ids, d, strict=True)
            ]
        conn.execute(insert(Score), score_rows)
    tag_m = np.array([[t in tags for t in TAGS] for _b, tags, _s in label_rows])
    sit_m = np.array([[s in sits for s in SITUATIONS] for _b, _t, sits in label_rows])
    n_c = len(CONFIGS)
    return InMemory(
        config=np.repeat(np.arange(n_c), len(scen_ids)),
        hausdorff_m=np.concatenate(all_d),
        tag_names=TAGS,
        tags=np.tile(tag_m, (n_c, 1)),
        situation_names=SITUATIONS,
        situations=np.tile(sit_m, (n_c, 1)),
    )


# --------------------------------------------------------------------------------- reference
def _stats(d: NDArray[np.float64], eps: float, deviation: float) -> list[float]:
    """n, % <= eps, % > deviation, median, p90 of ascending ``d`` (inf-safe interpolation,
    the convention of server.eval.compliance)."""
    out = [float(d.size)]
    if d.size == 0:
        return out + [float("nan")] * 4
    out += [
        100.0 * np.count_nonzero(d <= eps) / d.size,
        100.0 * np.count_nonzero(d > deviation) / d.size,
    ]
    for q in (0.5, 0.9):
        h = (d.size - 1) * q
        lo = int(np.floor(h))
        hi = min(lo + 1, d.size - 1)
        frac = h - lo
        out.append(
            float(d[lo]) if frac == 0.0 or d[lo] == d[hi] else float(d[lo] + (d[hi] - d[lo]) * frac)
        )
    return out


def reference(
    mem: InMemory, eps: float, deviation: float, grid: NDArray[np.float64]
) -> dict[str, Any]:
    """The overview's numbers by numpy from the in-memory arrays: the floor."""
    out: dict[str, Any] = {}
    for c in range(len(CONFIGS)):
        m = mem.config == c
        order = np.argsort(mem.hausdorff_m[m], kind="stable")
        d = mem.hausdorff_m[m][order]
        tags, sits = mem.tags[m][order], mem.situations[m][order]
        out[c] = {
            "total": _stats(d, eps, deviation),
            "cdf": 100.0 * np.searchsorted(d, grid, side="right") / d.size,
            "per_tag": {
                t: _stats(d[tags[:, i]], eps, deviation) for i, t in enumerate(mem.tag_names)
            },
            "per_situation": {
                s: _stats(d[sits[:, i]], eps, deviation) for i, s in enumerate(mem.situation_names)
            },
        }
    return out


def _same_numbers(api: dict[str, Any], ref: list[float]) -> bool:
    got = [api["n"], api["pct_compliant"], api["pct_deviation"], api["median"], api["p90"]]
    want = [None if not np.isfinite(x) else x for x in ref]
    return got == want


def check_against_reference(
    compliance: dict[str, Any], cdf: dict[str, Any], ref: dict[str, Any]
) -> None:
    """The endpoints' numbers are the reference's, exactly."""
    for c, (row, series) in enumerate(zip(compliance["data"], cdf["series"], strict=True)):
        r = ref[c]
        assert _same_numbers(row["total"], r["total"]), (row["label"], row["total"], r["total"])
        for kind in ("per_tag", "per_situation"):
            for name, stats in r[kind].items():
                if stats[0]:
                    assert _same_numbers(row[kind][name], stats), (row["label"], kind, name)
        want = [None if not np.isfinite(x) else float(x) for x in r["cdf"]]
        assert series["pct"] == want, series["label"]


# ------------------------------------------------------------------------------------ timing


def timed_ms(fn: Callable[[], Any], repeats: int) -> list[float]:
    ts = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        ts.append((time.perf_counter() - t) * 1e3)
    return ts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--rows", type=int, default=100_000, help="SYNTHETIC score rows")
    ap.add_argument("--bags", type=int, default=40, help="SYNTHETIC bags they are spread over")
    ap.add_argument("--failed", type=float, default=0.03, help="share of failed plans (inf)")
    ap.add_argument("--repeats", type=int, default=15, help="requests per figure (median)")
    ap.add_argument("--cold", type=int, default=3, help="requests after a cache clear (median)")
    ap.add_argument("--skip-old", action="store_true", help="do not time the per-row path")
    ap.add_argument("--keep", action="store_true", help="keep the temporary SIDEWALK_HOME")
    args = ap.parse_args()

    home = Path(tempfile.mkdtemp(prefix="bench-overview-"))
    os.environ["SIDEWALK_HOME"] = str(home)
    os.environ.pop("SIDEWALK_DATABASE_URL", None)
    try:
        run(args, home)
    finally:
        if args.keep:
            print(f"\nkept {home}")
        else:
            shutil.rmtree(home, ignore_errors=True)


def run(args: argparse.Namespace, home: Path) -> None:
    from fastapi.testclient import TestClient

    from server.api.config import ApiSettings
    from server.api.main import create_app
    from server.db import migrate
    from server.db.engine import get_engine
    from server.eval.compliance import default_thresholds
    from server.settings import get_settings
    from server.usecases import overview, reports

    migrate.upgrade()
    engine = get_engine()
    t0 = time.perf_counter()
    mem = populate(engine, rows=args.rows, bags=args.bags, failed=args.failed, seed=5)
    n = int(mem.hausdorff_m.size)
    print(
        f"SYNTHETIC benchmark rows: {n:,} scores ({len(CONFIGS)} planner configs, "
        f"{n // len(CONFIGS):,} scenarios in {args.bags} bags, "
        f"{np.isinf(mem.hausdorff_m).mean():.1%} inf) inserted in {time.perf_counter() - t0:.1f} s"
        f" into SQLite under {home}"
    )
    s = get_settings()
    eps, deviation = s.eps_m, s.deviation_m
    grid = default_thresholds(10.0, 0.05)

    app = create_app(ApiSettings(run_jobs=False))
    timer = ServerTimer(app)
    urls = {
        "compliance": f"/api/v1/results/compliance?dataset={DATASET}",
        "cdf": f"/api/v1/results/cdf?dataset={DATASET}",
    }
    cold: dict[str, list[float]] = {k: [] for k in urls}
    warm: dict[str, list[float]] = {}
    bodies: dict[str, Any] = {}
    with TestClient(timer) as client:
        for url in urls.values():  # warm-up: imports, the first connection
            assert client.get(url).status_code == 200
        for _ in range(args.cold):
            # As after a score write: nothing kept; the page's two requests share one load.
            overview.clear_cache()
            for k, url in urls.items():
                timer.times_ms.clear()
                r = client.get(url)
                assert r.status_code == 200, r.text
                cold[k].append(timer.times_ms[-1])
        for k, url in urls.items():
            timer.times_ms.clear()
            for _ in range(args.repeats):
                r = client.get(url)
                assert r.status_code == 200, r.text
            warm[k] = list(timer.times_ms)
            bodies[k] = r.json()

    ref_ms = timed_ms(lambda: reference(mem, eps, deviation, grid), args.repeats)
    check_against_reference(
        bodies["compliance"], bodies["cdf"], reference(mem, eps, deviation, grid)
    )
    print("endpoint numbers == numpy reference numbers: yes (every planner, label and CDF point)")

    old: dict[str, float] = {}
    if not args.skip_old:
        t = time.perf_counter()
        rows = reports.scores_of(engine, DATASET)
        old["load"] = (time.perf_counter() - t) * 1e3
        t = time.perf_counter()
        old_c = reports.compliance(rows, DATASET)
        old["compliance"] = (time.perf_counter() - t) * 1e3
        t = time.perf_counter()
        old_f = reports.cdf_series(rows, DATASET)
        old["cdf"] = (time.perf_counter() - t) * 1e3
        same = json.dumps(old_c) == json.dumps(bodies["compliance"]) and json.dumps(
            old_f
        ) == json.dumps(bodies["cdf"])
        print(
            "endpoint JSON == per-row path (reports.compliance / cdf_series) JSON: "
            + ("yes" if same else "NO")
        )
        if not same:
            raise SystemExit("the endpoints and the per-row path disagree")

    med = {k: statistics.median(v) for k, v in warm.items()}
    cmed = {k: statistics.median(v) for k, v in cold.items()}
    ref = statistics.median(ref_ms)
    both, cboth = med["compliance"] + med["cdf"], cmed["compliance"] + cmed["cdf"]
    print(
        f"\nserver time, ms (median of {args.repeats}; cold: median of {args.cold}, "
        "cache cleared)\n"
    )
    print(f"{'':62s} {'ms':>9s} {'/ ref':>8s}")
    lines = [
        ("OURS  GET /results/compliance (table + grid), kept answer", med["compliance"]),
        ("OURS  GET /results/cdf, kept answer", med["cdf"]),
        ("OURS  overview data, both requests, kept answer", both),
        ("OURS  GET /results/compliance, cold (after a score write)", cmed["compliance"]),
        ("OURS  GET /results/cdf, cold (next; shares the load)", cmed["cdf"]),
        ("OURS  overview data, both requests, cold", cboth),
        ("REFERENCE numpy from in-memory arrays (no database, no JSON)", ref),
    ]
    for label, v in lines:
        print(f"{label:62s} {v:9.1f} {v / ref:7.2f}x")
    if old:
        total_old = old["load"] + old["compliance"] + old["cdf"]
        print(
            f"{'BEFORE per-row path: load + compliance + cdf':62s} {total_old:9.0f} "
            f"{total_old / ref:7.2f}x   (load {old['load']:.0f}, compliance "
            f"{old['compliance']:.0f}, cdf {old['cdf']:.0f}; run once)"
        )
    load = os.getloadavg()
    verdict = "met" if both <= TARGET_MS else "NOT met"
    print(
        f"\ntarget <= {TARGET_MS:.0f} ms for the overview data at {n:,} rows: {verdict} with the "
        f"kept answer ({both:.1f} ms); cold {cboth:.0f} ms. Load average "
        f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} CPUs."
    )


if __name__ == "__main__":
    main()
