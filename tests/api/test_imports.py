"""POST /datasets/import: only paths inside the data roots, ingested as a job."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from tests.api.conftest import Env, assert_error, auth, make_client, wait_for


@pytest.fixture(scope="module")
def roots(env: Env, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A data root holding one generated (SYNTHETIC) bag, a symlink out, and a secret outside."""
    from server.sim.generate import generate

    base = tmp_path_factory.mktemp("roots")
    root = base / "root"
    (root / "campus").mkdir(parents=True)
    generate(
        root / "campus",
        robot="jackal",
        bags=1,
        seconds=12,
        seed=9,
        lidar_h_res_deg=6.0,
        camera=False,
    )
    outside = base / "outside"
    outside.mkdir()
    shutil.copy(next((root / "campus").glob("*.bag")), outside / "secret.bag")
    (root / "escape").symlink_to(outside, target_is_directory=True)
    (root / "notes.txt").write_text("not a bag")
    (root / "empty").mkdir()
    return {"root": root, "outside": outside}


@pytest.mark.parametrize(
    "path",
    [
        "../outside",
        "../outside/secret.bag",
        "campus/../../outside/secret.bag",
        "escape",  # a symlink inside the root that points outside it
        "escape/secret.bag",
        "/etc/passwd",
        "/etc/does-not-exist",  # refused without saying whether it exists
        "/",
    ],
)
def test_paths_outside_the_roots_are_refused(env, tokens, roots, path) -> None:
    path = path.replace("../outside", os.path.relpath(roots["outside"], roots["root"]))
    with make_client(data_roots=[roots["root"]]) as c:
        r = c.post(
            "/datasets/import", json={"path": path, "dataset": "x"}, headers=auth(tokens["admin"])
        )
    err = assert_error(r, 403, "outside_data_roots")
    assert "outside the data roots" in err["message"]


def test_absolute_path_into_outside_via_root_prefix_trick(env, tokens, roots) -> None:
    # /…/root-evil is not inside /…/root even though it starts with the same characters.
    evil = roots["root"].with_name(roots["root"].name + "-evil")
    evil.mkdir(exist_ok=True)
    with make_client(data_roots=[roots["root"]]) as c:
        r = c.post(
            "/datasets/import",
            json={"path": str(evil), "dataset": "x"},
            headers=auth(tokens["admin"]),
        )
    assert_error(r, 403, "outside_data_roots")


@pytest.mark.parametrize(
    ("path", "status", "code", "words"),
    [
        ("missing-folder", 404, "not_found", "does not exist"),
        ("notes.txt", 422, "validation_error", "not a .bag"),
        ("empty", 422, "validation_error", "no .bag files"),
        ("campus\x00.bag", 422, "validation_error", "body.path"),
        ("   ", 422, "validation_error", "empty"),
    ],
)
def test_bad_paths_inside_the_roots(env, tokens, roots, path, status, code, words) -> None:
    with make_client(data_roots=[roots["root"]]) as c:
        r = c.post(
            "/datasets/import", json={"path": path, "dataset": "x"}, headers=auth(tokens["admin"])
        )
    err = assert_error(r, status, code)
    assert words in err["message"]


def test_no_roots_configured_refuses_everything(env, tokens, roots) -> None:
    with make_client(data_roots=[]) as c:
        r = c.post(
            "/datasets/import",
            json={"path": str(roots["root"]), "dataset": "x"},
            headers=auth(tokens["admin"]),
        )
    assert_error(r, 403, "outside_data_roots")


def test_import_runs_as_a_job_and_the_bags_appear(env, tokens, roots) -> None:
    with make_client(data_roots=[roots["root"]], run_jobs=True, jobs_workers=1) as c:
        assert c.get("/datasets/roots", headers=auth(tokens["admin"])).json() == {
            "roots": [str(roots["root"])]
        }
        r = c.post(
            "/datasets/import",
            json={"path": "campus", "dataset": "imported"},
            headers=auth(tokens["admin"]),
        )
        assert r.status_code == 202, r.text
        job = r.json()
        assert job["kind"] == "ingest" and job["n_total"] == 1
        job = wait_for(c, job["id"], {"done", "failed"})
        assert job["status"] == "done", job
        [bag] = job["result"]["bags"]
        assert bag["status"] == "ingested" and bag["n_scenarios"] > 0
        assert job["synthetic"] is True
        bags = c.get("/bags", params={"dataset": "imported"}).json()
        assert bags["count"] == 1 and bags["data"][0]["synthetic"] is True
        # Importing the same folder again skips the unchanged bag.
        again = c.post(
            "/datasets/import",
            json={"path": "campus", "dataset": "imported"},
            headers=auth(tokens["admin"]),
        ).json()
        again = wait_for(c, again["id"], {"done", "failed"})
        assert again["result"]["bags"][0]["status"] == "skipped"
