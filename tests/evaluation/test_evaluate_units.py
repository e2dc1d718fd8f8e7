"""Per-unit reuse in stage ``evaluate``: one unit per (suite, method, training seed), one per
suite for the planner; adding a seed evaluates only the new seed's units, a changed checkpoint
only the units that run it, and the outputs are the bytes a run that computes everything
writes."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml
from eval_factories import eval_task_demos, make_checkpoint, write_demo_dataset

from bcnav_pipeline.evaluation import summary
from bcnav_pipeline.evaluation.plan import UNTRAINED_SEED, EvalJob, eval_units, plan_jobs
from bcnav_pipeline.pipeline import Registry, run_stage
from bcnav_pipeline.project import open_project
from bcnav_pipeline.stages import evaluate

METHODS = ["bc", "bc_masked", "planner"]
TASKS = 6  # 3 eval tasks in each of simple_train and simple_test; 1 trial each
TRIALS = "stages/evaluate/simple/trials.parquet"
ROLLOUTS = "datasets/simple/eval_rollouts"
UNITS = "stages/evaluate/simple/units"


def _make_project(root: Path, monkeypatch) -> Path:
    monkeypatch.delenv("BCNAV_PARAMS", raising=False)
    monkeypatch.delenv("BCNAV_WORLDS_PATH", raising=False)
    root.mkdir()
    params = {
        "suites": {"simple": {"train_world": "simple_train", "test_world": "simple_test"}},
        "train": {"methods": ["bc"], "seeds": [0]},
        "evaluate": {"methods": METHODS, "trials_per_task": 1, "max_decisions": 3,
                     "decision_time_s": 2.0, "workers": 1},
    }
    (root / "params.yaml").write_text(yaml.safe_dump(params))
    for seed in (0, 1, 2):
        make_checkpoint(root / f"stages/finetune/simple/bc/seed-{seed}", "bc", seed=seed)
    write_demo_dataset(root / "datasets/simple/human_eval_raw",
                       eval_task_demos(["simple_train", "simple_test"]))
    return root


def _run(root: Path, seeds: list[int], **kwargs) -> dict:
    """Run the stage with ``train.seeds=seeds``; its run.json, unit lists sorted."""
    project = open_project(root, registry=Registry([evaluate.STAGE]),
                           overrides=[f"train.seeds={json.dumps(seeds)}"])
    run_stage(project, "evaluate", **kwargs)
    run = json.loads((root / "stages/evaluate/run.json").read_text())
    run["units"] = {k: sorted(v) for k, v in run["units"].items()}
    return run


def _files(root: Path) -> dict[str, bytes]:
    paths = [root / TRIALS, *sorted(p for p in (root / ROLLOUTS).rglob("*") if p.is_file()),
             *sorted((root / UNITS).iterdir())]
    return {str(p.relative_to(root)): p.read_bytes() for p in paths}


def _counting_run_job(monkeypatch) -> list[str]:
    """Replace the stage's worker function with one that records each job's unit."""
    calls: list[str] = []
    real = evaluate.run_job

    def counted(job: EvalJob):
        calls.append(job.unit)
        return real(job)

    monkeypatch.setattr(evaluate, "run_job", counted)
    return calls


@pytest.fixture(scope="module")
def seeded(tmp_path_factory):
    """A project evaluated with seeds [0] and then [0, 1]: (root, run.json of each, the units
    the second run's jobs belonged to)."""
    mp = pytest.MonkeyPatch()
    try:
        root = _make_project(tmp_path_factory.mktemp("units") / "project", mp)
        first = _run(root, [0])
        calls = _counting_run_job(mp)
        second = _run(root, [0, 1])
        yield root, first, second, list(calls)
    finally:
        mp.undo()


def test_adding_a_seed_evaluates_only_that_seed(seeded) -> None:
    root, first, second, calls = seeded
    assert first["units"] == {"reused": [], "computed": [
        "simple/bc/seed-0", "simple/bc_masked/seed-0", "simple/planner"]}
    assert second["units"] == {
        "reused": ["simple/bc/seed-0", "simple/bc_masked/seed-0", "simple/planner"],
        "computed": ["simple/bc/seed-1", "simple/bc_masked/seed-1"]}
    assert sorted(set(calls)) == ["simple/bc/seed-1", "simple/bc_masked/seed-1"]
    assert len(calls) == 2 * TASKS and second["records"]["jobs"] == 2 * TASKS
    assert second["records"]["jobs_reused"] == 3 * TASKS
    assert sorted(p.name for p in (root / UNITS).iterdir()) == [
        "bc-seed-0.parquet", "bc-seed-1.parquet", "bc_masked-seed-0.parquet",
        "bc_masked-seed-1.parquet", "planner.parquet"]


def test_reused_units_give_the_bytes_of_a_full_run(seeded) -> None:
    root, *_ = seeded
    incremental = _files(root)
    full = _run(root, [0, 1], force=True, reuse=False)
    assert full["units"]["reused"] == [] and full["records"]["jobs"] == 5 * TASKS
    assert _files(root) == incremental


def test_planner_is_one_seedless_unit_reported_once(seeded) -> None:
    root, *_ = seeded
    trials = pd.read_parquet(root / TRIALS)
    planner = trials[trials["method"] == "planner"]
    assert len(planner) == TASKS and set(planner["seed"]) == {UNTRAINED_SEED}
    assert set(trials.loc[trials["method"] == "bc", "seed"]) == {0, 1}
    assert not trials.duplicated(["world", "task_id", "method", "seed", "trial"]).any()
    seeds = summary.seed_table(trials)
    assert (seeds[seeds["method"] == "planner"].groupby("world").size() == 1).all()
    assert (seeds[seeds["method"] == "bc"].groupby("world").size() == 2).all()


def test_a_changed_checkpoint_recomputes_only_the_units_that_run_it(seeded, monkeypatch) -> None:
    root, *_ = seeded
    _run(root, [0, 1])  # up to date whatever the earlier tests ran: skipped or reusing
    before = pd.read_parquet(root / TRIALS)
    make_checkpoint(root / "stages/finetune/simple/bc/seed-0", "bc", seed=7)
    calls = _counting_run_job(monkeypatch)
    run = _run(root, [0, 1])
    assert run["units"] == {
        "reused": ["simple/bc/seed-1", "simple/bc_masked/seed-1", "simple/planner"],
        "computed": ["simple/bc/seed-0", "simple/bc_masked/seed-0"]}
    assert sorted(set(calls)) == ["simple/bc/seed-0", "simple/bc_masked/seed-0"]
    after = pd.read_parquet(root / TRIALS)
    unchanged = ~((after["seed"] == 0) & after["method"].isin(["bc", "bc_masked"]))
    pd.testing.assert_frame_equal(after[unchanged], before[unchanged])


def test_dropping_seeds_keeps_the_planner_and_drops_their_parts(seeded) -> None:
    root, *_ = seeded
    _run(root, [0, 1])
    run = _run(root, [1])
    assert run["units"] == {"reused": ["simple/bc/seed-1", "simple/bc_masked/seed-1",
                                       "simple/planner"], "computed": []}
    assert run["records"]["jobs"] == 0
    assert sorted(p.name for p in (root / UNITS).iterdir()) == [
        "bc-seed-1.parquet", "bc_masked-seed-1.parquet", "planner.parquet"]
    trials = pd.read_parquet(root / TRIALS)
    assert set(zip(trials["method"], trials["seed"])) == {
        ("bc", 1), ("bc_masked", 1), ("planner", UNTRAINED_SEED)}


def test_units_and_jobs_of_a_plan_agree() -> None:
    from bcnav_pipeline.config import Params

    params = Params.model_validate({
        "suites": {"simple": {"train_world": "simple_train", "test_world": "simple_test"}},
        "train": {"methods": ["bc"], "seeds": [3, 5]},
        "evaluate": {"methods": ["bc", "planner"], "trials_per_task": 2},
    })
    units = eval_units(params)
    assert [u.key for u in units] == ["simple/bc/seed-3", "simple/bc/seed-5", "simple/planner"]
    assert units[0].checkpoint == "stages/finetune/simple/bc/seed-3"
    jobs = plan_jobs(params, {}, lambda rel: "/abs/" + rel)
    assert [j.unit for j in jobs[:3]] == [u.key for u in units]
    assert {j.seed for j in jobs if j.method == "planner"} == {UNTRAINED_SEED}
