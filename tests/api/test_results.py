from __future__ import annotations

import csv
import io
import json

import pyarrow.parquet as pq

from tests.api.conftest import assert_error


def test_cdf(client) -> None:
    body = client.get("/results/cdf", params={"dataset": "sim", "planners": "move_base"}).json()
    assert body["synthetic"] is True and len(body["thresholds"]) == 201
    [s] = body["series"]
    assert s["planner"] == "move_base" and len(s["pct"]) == 201
    assert s["pct"] == sorted(s["pct"]) and 0 <= s["pct"][0] <= s["pct"][-1] <= 100
    both = client.get("/results/cdf", params={"dataset": "sim"}).json()
    assert {x["planner"] for x in both["series"]} == {"straight_line", "move_base"}


def test_compliance(client) -> None:
    body = client.get("/results/compliance", params={"dataset": "sim"}).json()
    assert body["synthetic"] is True
    by = {p["planner"]: p for p in body["data"]}
    assert set(by) == {"straight_line", "move_base"}
    t = by["move_base"]["total"]
    assert t["n"] > 0 and 0 <= t["pct_compliant"] <= 100 and t["eps"] == 1.0
    assert isinstance(by["move_base"]["per_tag"], dict)


def test_exports(client) -> None:
    r = client.get("/results/export.csv", params={"dataset": "sim"})
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(r.text)))
    assert rows and all(row["synthetic"] == "True" for row in rows)
    assert {row["planner"] for row in rows} == {"straight_line", "move_base"}
    p = client.get("/results/export.parquet", params={"dataset": "sim"})
    table = pq.read_table(io.BytesIO(p.content))
    assert table.num_rows == len(rows) and all(table.column("synthetic").to_pylist())
    assert json.loads(table.schema.metadata[b"sidewalk"])["synthetic"] is True


def test_errors(client) -> None:
    assert_error(client.get("/results/cdf", params={"dataset": "nope"}), 404, "not_found")
    assert_error(client.get("/results/compliance"), 422, "validation_error")
    assert_error(
        client.get("/results/cdf", params={"dataset": "sim", "planners": "cohan"}), 404, "not_found"
    )
