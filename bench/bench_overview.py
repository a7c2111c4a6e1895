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
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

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


def populate(engine: Any, *, rows: int, bags: int, failed: float, seed: int) -> int:
    """Insert the SYNTHETIC dataset; returns the number of score rows written."""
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
        for pc_id, (_p, median_m) in zip(pc_ids, CONFIGS, strict=True):
            d = rng.lognormal(np.log(median_m), 0.8, size=len(scen_ids))
            d[rng.random(len(scen_ids)) < failed] = np.inf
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
    return len(score_rows)
