"""Stage ``evaluate`` (then ``report``) on the built-in simple suite with tiny budgets and
untrained checkpoints."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
import yaml
from eval_factories import eval_task_demos, make_checkpoint, write_demo_dataset

from bcnav_pipeline.data import dataset_content_hash, read_episode_records, read_provenance
from bcnav_pipeline.pipeline import Registry, run_stage
from bcnav_pipeline.project import open_project
from bcnav_pipeline.stages import evaluate, report

METHODS = ["bc", "bojarski", "pfeiffer", "planner", "bc_pretrain_only", "bc_masked", "human_route"]


def _make_project(tmp_path, monkeypatch, workers: int = 1, methods=METHODS):
    monkeypatch.delenv("BCNAV_PARAMS", raising=False)
    monkeypatch.delenv("BCNAV_WORLDS_PATH", raising=False)
    root = tmp_path / "project"
    root.mkdir()
    params = {
        "suites": {"simple": {"train_world": "simple_train", "test_world": "simple_test"}},
        "train": {"methods": ["bc", "bojarski", "pfeiffer"], "seeds": [0]},
        "evaluate": {"methods": methods, "trials_per_task": 1, "max_decisions": 3,
                     "decision_time_s": 2.0, "workers": workers},
        "report": {"bootstrap_samples": 100},
    }
    (root / "params.yaml").write_text(yaml.safe_dump(params))
    for m in ("bc", "bojarski", "pfeiffer"):
        make_checkpoint(root / f"stages/finetune/simple/{m}/seed-0", m)
    make_checkpoint(root / "stages/pretrain/simple/bc/seed-0", "bc", seed=1)
    write_demo_dataset(root / "datasets/simple/human_eval_raw",
                       eval_task_demos(["simple_train", "simple_test"]))
    return root


def _project(root):
    return open_project(root, registry=Registry([evaluate.STAGE, report.STAGE]))


@pytest.fixture(scope="module")
def evaluated(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    try:
        root = _make_project(tmp_path_factory.mktemp("eval"), mp)
        run_stage(_project(root), "evaluate")
        yield root
    finally:
        mp.undo()


def test_trials_table(evaluated) -> None:
    trials = pd.read_parquet(evaluated / "stages/evaluate/simple/trials.parquet")
    assert len(trials) == 6 * len(METHODS)  # 6 eval tasks x methods x 1 trial x 1 seed
    assert set(trials["world_role"]) == {"train", "test"}
    assert set(trials["method"]) == set(METHODS)
    assert trials.groupby("world")["task_id"].nunique().to_dict() == {
        "simple_train": 3, "simple_test": 3}
    # the same trial index starts every method from the same (jittered) pose
    first = trials.assign(x0=trials["traj_x_m"].map(lambda v: v[0]),
                          y0=trials["traj_y_m"].map(lambda v: v[0]))
    assert (first.groupby(["world", "task_id"])[["x0", "y0"]].nunique() == 1).all().all()
    ok = trials["success"]
    assert trials.loc[ok, "inv_mhd"].map(math.isfinite).all()
    assert trials.loc[~ok, "inv_mhd"].isna().all()
    assert (trials["success"].astype(int) + trials["collided"].astype(int)
            + trials["timed_out"].astype(int) == 1).all()
    waypoint = trials[~trials["method"].isin(["bojarski", "pfeiffer"])]
    assert waypoint["decision_steps"].between(0, 3).all()
    e2e = trials[trials["method"].isin(["bojarski", "pfeiffer"])]
    assert (e2e["time_s"] <= 6.0 + 1e-9).all()  # 3 decisions x 2 s
    assert (trials["path_length_m"] >= 0).all()
    assert np.isfinite(trials["min_target_clearance_m"]).all()


def test_rollout_dataset_has_one_episode_per_trial(evaluated) -> None:
    trials = pd.read_parquet(evaluated / "stages/evaluate/simple/trials.parquet")
    records = read_episode_records(evaluated / "datasets/simple/eval_rollouts")
    assert len(records) == len(trials)
    meta = records[0].metadata
    assert meta.source == "rollout" and meta.extra["method"] in METHODS
    assert sorted(r.length for r in records) == sorted(len(x) for x in trials["traj_x_m"])
    run = json.loads((evaluated / "stages/evaluate/run.json").read_text())
    assert run["records"]["simple.trials"] == len(trials)
    assert run["seeds"]["evaluate"] == 0


def test_rerun_is_identical_and_report_builds(evaluated) -> None:
    table = evaluated / "stages/evaluate/simple/trials.parquet"
    before = pd.read_parquet(table)
    hash_before = dataset_content_hash(evaluated / "datasets/simple/eval_rollouts")
    run_stage(_project(evaluated), "evaluate", force=True)
    pd.testing.assert_frame_equal(pd.read_parquet(table), before)
    assert dataset_content_hash(evaluated / "datasets/simple/eval_rollouts") == hash_before
    run_stage(_project(evaluated), "report")
    metrics = json.loads((evaluated / "reports/metrics.json").read_text())
    assert set(metrics["rows"]["simple"]) == {"simple_train", "simple_test"}
    assert set(metrics["rows"]["simple"]["simple_test"]) == {*METHODS, "human"}
    html = (evaluated / "reports/index.html").read_text()
    assert "simple_train" in html and "6.0 s" in html  # the baselines' time budget


def test_two_workers_give_the_same_table(evaluated, tmp_path, monkeypatch) -> None:
    root = _make_project(tmp_path, monkeypatch, workers=2, methods=["bc", "planner"])
    run_stage(_project(root), "evaluate")
    two = pd.read_parquet(root / "stages/evaluate/simple/trials.parquet")
    one = pd.read_parquet(evaluated / "stages/evaluate/simple/trials.parquet")
    one = one[one["method"].isin(["bc", "planner"])].reset_index(drop=True)
    pd.testing.assert_frame_equal(two, one)


def test_corrupt_checkpoint_is_an_input_error(tmp_path, monkeypatch) -> None:
    from bcnav_pipeline.pipeline import StageInputError

    root = _make_project(tmp_path, monkeypatch, methods=["bc"])
    (root / "stages/finetune/simple/bc/seed-0/config.json").write_text("{}")
    with pytest.raises(StageInputError, match=r"seed-0"):
        run_stage(_project(root), "evaluate")
    assert not (root / "stages/evaluate/simple/trials.parquet").exists()


def test_rollout_dataset_records_stage_provenance(evaluated) -> None:
    made_by = read_provenance(evaluated / "datasets/simple/eval_rollouts")["provenance"]
    assert made_by["stage"] == evaluate.NAME and made_by["suite"] == "simple"
    assert made_by["params"] == _project(evaluated).params.slice(evaluate.STAGE.params)
    assert "git_sha" not in made_by
