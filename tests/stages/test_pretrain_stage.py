"""Stage pretrain on tiny datasets in a temporary project."""

from __future__ import annotations

import json
import shutil

import pytest
from conftest import REPO_ROOT
from data_factories import make_dataset

from bcnav_pipeline.pipeline import Registry, StageInputError, run_stage
from bcnav_pipeline.project import open_project
from bcnav_pipeline.stages import finetune, pretrain
from bcnav_pipeline.training import load_checkpoint

TINY = [
    "suites={simple: {train_world: simple_train, test_world: simple_test}}",
    "train.pretrain.epochs=2",
    "train.finetune.epochs=1",
    "train.workers=1",
    "train.checkpoint_every_epochs=1",
    "train.seeds=[0, 1]",
]


def make_training_project(root, sources=("planner", "human")):
    root.mkdir(parents=True, exist_ok=True)
    shutil.copy(REPO_ROOT / "params.yaml", root / "params.yaml")
    for source in sources:
        make_dataset(root / f"datasets/simple/{source}_train", kind="train", num_episodes=3, num_frames=5)
        make_dataset(root / f"datasets/simple/{source}_raw", kind="raw", num_episodes=2, num_frames=12)
    return root


def open_training_project(root, *overrides):
    registry = Registry([pretrain.STAGE, finetune.STAGE])
    return open_project(root=root, overrides=[*TINY, *overrides], registry=registry)


def test_pretrain_declares_inputs_and_outputs(tmp_path):
    project = open_training_project(make_training_project(tmp_path / "p"))
    params = project.params
    assert pretrain.STAGE.inputs(params) == [
        "datasets/simple/planner_train",
        "datasets/simple/planner_raw",
    ]
    assert pretrain.STAGE.outputs(params) == ["stages/pretrain/simple"]


def test_pretrain_writes_a_checkpoint_per_method_and_seed(tmp_path):
    root = make_training_project(tmp_path / "p")
    result = run_stage(open_training_project(root), "pretrain")
    assert result.status == "ran"
    for method in ("bc", "bojarski", "pfeiffer"):
        for seed in (0, 1):
            folder = root / f"stages/pretrain/simple/{method}/seed-{seed}"
            policy = load_checkpoint(folder, expected_method=method)
            assert policy.method == method
            rows = (folder / "log.csv").read_text().strip().splitlines()
            assert len(rows) == 1 + 2  # header + 2 epochs
    assert not (root / "stages/pretrain/simple/bc_human_only").exists()
    run = json.loads((root / "stages/pretrain/run.json").read_text())
    text = json.dumps(run)
    assert "wall_seconds" in text and "train.seed-1" in text
    # the bc run trained on all 3 x (5, 6, 7) = 18 decision samples
    meta = json.loads((root / "stages/pretrain/simple/bc/seed-0/config.json").read_text())
    assert meta["extra"]["train_rows"] == 18
    # unchanged inputs and params: skipped
    assert run_stage(open_training_project(root), "pretrain").status == "skipped"


def test_pretrain_on_a_corrupt_dataset_is_an_input_error(tmp_path):
    root = make_training_project(tmp_path / "p")
    for parquet in (root / "datasets/simple/planner_train/data").rglob("*.parquet"):
        parquet.write_bytes(b"not parquet")
    with pytest.raises(StageInputError, match="planner_train"):
        run_stage(open_training_project(root, "train.methods=[bc]"), "pretrain")


def folder_bytes(folder):
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def test_adding_a_seed_trains_only_the_new_seed(tmp_path):
    root = make_training_project(tmp_path / "p")
    one = ("train.methods=[bc, bc_human_only]", "train.seeds=[0]")
    two = ("train.methods=[bc, bc_human_only]", "train.seeds=[0, 1]")
    for stage_name in ("pretrain", "finetune"):
        assert run_stage(open_training_project(root, *one), stage_name).status == "ran"
    seed0 = {d: folder_bytes(root / d) for d in (
        "stages/pretrain/simple/bc/seed-0", "stages/finetune/simple/bc/seed-0",
        "stages/finetune/simple/bc_human_only/seed-0")}
    for stage_name in ("pretrain", "finetune"):
        result = run_stage(open_training_project(root, *two), stage_name)
        assert result.status == "ran" and result.reasons[0] == "params changed: train.seeds"
        run = json.loads((root / f"stages/{stage_name}/run.json").read_text())
        expected = ["simple/bc/seed-1"] + (["simple/bc_human_only/seed-1"] if stage_name == "finetune" else [])
        assert run["units"]["computed"] == expected
        assert [(r["method"], r["seed"]) for r in run["records"]["runs"]] == [
            (key.split("/")[1], 1) for key in expected]
    for folder, files in seed0.items():
        assert folder_bytes(root / folder) == files, folder
    assert load_checkpoint(root / "stages/finetune/simple/bc/seed-1", expected_method="bc").method == "bc"
    # a phase param is part of every unit: all of them train again
    run_stage(open_training_project(root, *two, "train.pretrain.learning_rate=0.002"), "pretrain")
    run = json.loads((root / "stages/pretrain/run.json").read_text())
    assert run["units"] == {"reused": [], "computed": ["simple/bc/seed-0", "simple/bc/seed-1"]}


def test_checkpoint_folders_hold_no_wall_clock_or_machine_paths(tmp_path):
    root = make_training_project(tmp_path / "p")
    project = open_training_project(root, "train.methods=[bc]", "train.seeds=[0]")
    run_stage(project, "pretrain")
    run_stage(project, "finetune")
    folder = root / "stages/finetune/simple/bc/seed-0"
    header = (folder / "log.csv").read_text().splitlines()[0].split(",")
    assert "seconds" not in header
    config = json.loads((folder / "config.json").read_text())
    assert config["extra"]["initialised_from"] == "stages/pretrain/simple/bc/seed-0"
    assert str(root) not in "".join(p.read_text(errors="ignore") for p in folder.iterdir() if p.suffix in (".json", ".csv"))
    run = json.loads((root / "stages/finetune/run.json").read_text())
    assert run["records"]["runs"][0]["train_seconds"] >= 0
