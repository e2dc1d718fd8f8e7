"""Each stage that fans work out (planner demos, ingest, training, evaluation) runs on a local
Ray instance (``parallel.executor: ray``) and writes what it writes in this process."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import torch
from data_factories import make_dataset
from eval_factories import eval_task_demos, make_checkpoint, write_demo_dataset

from bcnav_pipeline.config import Params
from bcnav_pipeline.pipeline import Project, Registry, run_stage
from bcnav_pipeline.stages import evaluate, generate_planner_demos, ingest_human_demos, pretrain
from bcnav_pipeline.training import load_checkpoint

ray = pytest.importorskip("ray", reason="ray is an optional extra (pip install 'ray[default]')")

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module", autouse=True)
def local_ray():
    """One local instance for the module; the stages find it running and leave it so."""
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield
    finally:
        ray.shutdown()


def _params(**sections) -> Params:
    data = {"suites": {"simple": {"train_world": "simple_train", "test_world": "simple_test"}},
            **sections}
    return Params.model_validate(data)


def _run_both(tmp_path: Path, stage, params: Params, prepare=lambda root: None) -> tuple[Path, Path]:
    """Run ``stage`` in this process and on Ray, in two fresh project roots."""
    roots = []
    for executor in ("process", "ray"):
        root = tmp_path / executor
        root.mkdir()
        prepare(root)
        p = params.model_copy(deep=True)
        p.parallel.executor = executor
        run_stage(Project(root=root, params=p, registry=Registry([stage.STAGE])), stage.STAGE.name)
        roots.append(root)
    return roots[0], roots[1]


def _same_dataset(a: Path, b: Path) -> None:
    files = sorted(p.relative_to(a) for p in a.rglob("*.parquet"))
    assert files and files == sorted(p.relative_to(b) for p in b.rglob("*.parquet"))
    for rel in files:
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel
    for rel in ("meta/info.json", "meta/stats.json"):
        assert json.loads((a / rel).read_text()) == json.loads((b / rel).read_text())


def test_planner_demos_on_ray(tmp_path) -> None:
    params = _params(generate={"episodes_per_suite": 2, "workers": 1, "seed": 3})
    here, there = _run_both(tmp_path, generate_planner_demos, params)
    _same_dataset(here / "datasets/simple/planner_raw", there / "datasets/simple/planner_raw")


def test_ingest_on_ray(tmp_path) -> None:
    params = _params(ingest={"demos_per_task": 1, "eval_demos_per_task": 1})
    here, there = _run_both(tmp_path, ingest_human_demos, params)
    for name in ("human_raw", "human_eval_raw"):
        _same_dataset(here / "datasets/simple" / name, there / "datasets/simple" / name)


def test_training_on_ray(tmp_path) -> None:
    params = _params(train={"methods": ["bc"], "seeds": [0, 1], "workers": 1,
                            "pretrain": {"epochs": 2}})

    def prepare(root: Path) -> None:
        make_dataset(root / "datasets/simple/planner_train", kind="train", num_episodes=3,
                     num_frames=5)

    here, there = _run_both(tmp_path, pretrain, params, prepare)
    for seed in (0, 1):
        run = f"stages/pretrain/simple/bc/seed-{seed}"
        a = load_checkpoint(here / run).model.state_dict()
        b = load_checkpoint(there / run).model.state_dict()
        assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


def test_evaluation_on_ray(tmp_path) -> None:
    params = _params(train={"methods": ["bc"], "seeds": [0]},
                     evaluate={"methods": ["bc", "planner"], "trials_per_task": 2,
                               "max_decisions": 3, "workers": 1})

    def prepare(root: Path) -> None:
        make_checkpoint(root / "stages/finetune/simple/bc/seed-0", "bc")
        write_demo_dataset(root / "datasets/simple/human_eval_raw",
                           eval_task_demos(["simple_train", "simple_test"]))

    here, there = _run_both(tmp_path, evaluate, params, prepare)
    trials = "stages/evaluate/simple/trials.parquet"
    assert len(pd.read_parquet(here / trials)) == 6 * 2 * 2
    assert (here / trials).read_bytes() == (there / trials).read_bytes()
    _same_dataset(here / "datasets/simple/eval_rollouts", there / "datasets/simple/eval_rollouts")


def test_a_job_error_on_ray_keeps_its_type(tmp_path) -> None:
    from bcnav_pipeline.pipeline import StageInputError

    params = _params(train={"methods": ["bc"], "seeds": [0]},
                     evaluate={"methods": ["bc"], "trials_per_task": 1})
    params.parallel.executor = "ray"
    root = tmp_path / "project"
    make_checkpoint(root / "stages/finetune/simple/bc/seed-0", "bc")
    (root / "stages/finetune/simple/bc/seed-0/config.json").write_text("{}")
    write_demo_dataset(root / "datasets/simple/human_eval_raw",
                       eval_task_demos(["simple_train", "simple_test"]))
    with pytest.raises(StageInputError, match=r"seed-0"):
        run_stage(Project(root=root, params=params, registry=Registry([evaluate.STAGE])),
                  evaluate.NAME)
