"""Training is reproducible on the CPU: same data, config and seed give bit-identical weights
and identical scores in separate processes, whatever their default torch thread count."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import torch

from server.learn.checkpoints import read_file
from tests.learn.fixtures import engine, learn_root, one_thread  # noqa: F401 (pytest fixtures)

# Run in a fresh interpreter: trains bc with the DEFAULT num_threads (TINY's other settings),
# scores it on the small lab dataset in-process, and prints what the parent compares.
SCRIPT = """
import json, sys
import torch
from sqlmodel import Session, select
from server.db.engine import get_engine
from server.db.models import Score
from server.eval.evaluate import PlannerSpec, evaluate
from server.learn.bev import BEVConfig
from server.learn.train import TrainConfig, train_model
from server.settings import get_settings

name = sys.argv[1]
threads_at_start = torch.get_num_threads()
cfg = TrainConfig(epochs=2, width=8, batch_size=32, bev=BEVConfig(resolution_m=0.2))
engine, home = get_engine(), get_settings().home
row = train_model("bc", engine=engine, home=home, dataset="campus", name=name, config=cfg)
[run] = evaluate("lab", [PlannerSpec("bc", (("checkpoint", name),))], engine=engine, home=home)
with Session(engine) as s:
    q = select(Score.scenario_id, Score.hausdorff)
    scores = s.exec(q.where(Score.planner_config_id == run.planner_config_id)).all()
print(json.dumps({
    "threads_at_start": threads_at_start,
    "threads_after": torch.get_num_threads(),
    "content_hash": row.content_hash,
    "path": row.path,
    "scores": sorted([int(a), float(b)] for a, b in scores),
}))
"""


def _train_in_subprocess(name: str, threads: int) -> dict:
    env = {
        **os.environ,
        "OMP_NUM_THREADS": str(threads),
        "MKL_NUM_THREADS": str(threads),
    }
    done = subprocess.run(
        [sys.executable, "-c", SCRIPT, name],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert done.returncode == 0, done.stderr[-4000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_weights_and_scores_do_not_depend_on_the_thread_count(engine, home: Path) -> None:
    one = _train_in_subprocess("one-thread", 1)
    # The second run rebuilds the learning cache too, so the whole pipeline is compared.
    shutil.rmtree(home / "learn")
    two = _train_in_subprocess("two-threads", 2)
    assert (one["threads_at_start"], two["threads_at_start"]) == (1, 2)  # the env took effect
    assert (one["threads_after"], two["threads_after"]) == (1, 2)  # restored after training
    assert one["content_hash"] == two["content_hash"]
    a = read_file(home / one["path"])["nets"]["bc"]["state_dict"]
    b = read_file(home / two["path"])["nets"]["bc"]["state_dict"]
    assert a.keys() == b.keys()
    for k in a:
        assert torch.equal(a[k], b[k]), k
    assert one["scores"] and one["scores"] == two["scores"]
