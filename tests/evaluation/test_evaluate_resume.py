"""A ``bcnav stage run evaluate`` killed with SIGKILL after some jobs: the rerun computes only
the missing jobs and writes the same bytes as an uninterrupted run (process pool and Ray)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml
from eval_factories import eval_task_demos, write_demo_dataset

from bcnav_pipeline.pipeline import SCRATCH_DIRNAME, run_stage
from bcnav_pipeline.project import open_project

TRIALS = "stages/evaluate/simple/trials.parquet"
ROLLOUTS = "datasets/simple/eval_rollouts/data"
JOBS = 6  # 6 eval tasks, 10 trials each: one job per task


def _project(root: Path) -> Path:
    root.mkdir()
    params = {
        "suites": {"simple": {"train_world": "simple_train", "test_world": "simple_test"}},
        "train": {"methods": ["bc"], "seeds": [0]},
        "evaluate": {"methods": ["planner"], "trials_per_task": 10, "max_decisions": 2,
                     "workers": 2},
    }
    (root / "params.yaml").write_text(yaml.safe_dump(params))
    write_demo_dataset(root / "datasets/simple/human_eval_raw",
                       eval_task_demos(["simple_train", "simple_test"]))
    return root


def _scratch_jobs(root: Path) -> list[Path]:
    return sorted((root / "stages/evaluate" / SCRATCH_DIRNAME).glob("*/job-*.pkl"))


def _evaluate(root: Path, *sets: str) -> subprocess.Popen:
    env = {**os.environ, "BCNAV_ROOT": str(root)}
    env.pop("BCNAV_PARAMS", None)
    args = [arg for s in sets for arg in ("-S", s)]
    return subprocess.Popen([sys.executable, "-m", "bcnav_pipeline.cli", "stage", "run",
                             "evaluate", *args], cwd=root, env=env, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _files(root: Path) -> dict[str, bytes]:
    paths = [root / TRIALS, *sorted((root / ROLLOUTS).rglob("*.parquet"))]
    return {str(p.relative_to(root)): p.read_bytes() for p in paths}


def _kill_resume_compare(tmp_path: Path, monkeypatch, *sets: str) -> None:
    monkeypatch.delenv("BCNAV_PARAMS", raising=False)
    monkeypatch.delenv("BCNAV_WORLDS_PATH", raising=False)
    root = _project(tmp_path / "project")
    proc = _evaluate(root, *sets)
    deadline = time.monotonic() + 300
    while len(_scratch_jobs(root)) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the stage and its workers, as an OOM kill would
    proc.wait(timeout=60)
    kept = len(_scratch_jobs(root))
    assert 2 <= kept < JOBS, "the run was not killed half-way"
    assert not (root / TRIALS).exists()

    resumed = _evaluate(root, *sets)
    _, err = resumed.communicate(timeout=600)
    assert resumed.returncode == 0, err.decode()[-2000:]
    records = json.loads((root / "stages/evaluate/run.json").read_text())["records"]
    assert records["jobs"] == JOBS and records["jobs_resumed"] == kept
    assert not (root / "stages/evaluate" / SCRATCH_DIRNAME).exists()
    after_resume = _files(root)

    # uninterrupted, from scratch (no unit reused), in this process
    run_stage(open_project(root, overrides=["evaluate.workers=1"]), "evaluate", force=True,
              reuse=False)
    assert json.loads((root / "stages/evaluate/run.json").read_text())["records"][
        "jobs_resumed"] == 0
    assert _files(root) == after_resume


@pytest.mark.slow
def test_killed_pool_run_resumes_to_the_same_bytes(tmp_path, monkeypatch) -> None:
    _kill_resume_compare(tmp_path, monkeypatch)


@pytest.mark.slow
def test_killed_ray_run_resumes_to_the_same_bytes(tmp_path, monkeypatch) -> None:
    pytest.importorskip("ray")
    _kill_resume_compare(tmp_path, monkeypatch, "parallel.executor=ray")
