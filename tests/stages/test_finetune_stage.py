"""Stage finetune: initialised from pretrain, bc_human_only from scratch."""

from __future__ import annotations

import csv
import json
import shutil
from dataclasses import replace

import torch
from data_factories import KIND_FEATURES, make_episodes
from test_pretrain_stage import make_training_project, open_training_project

from bcnav_pipeline.constants import RAW_EPISODE_INDEX_KEY, SEGMENT_PHASE_KEY
from bcnav_pipeline.data.writer import write_dataset
from bcnav_pipeline.pipeline import run_stage
from bcnav_pipeline.training import load_checkpoint


def test_finetune_declares_the_pretrain_folder_as_input_and_one_folder_per_suite(tmp_path):
    root = make_training_project(tmp_path / "p")
    params = open_training_project(root, "train.seeds=[0]").params
    from bcnav_pipeline.stages import finetune

    inputs = finetune.STAGE.inputs(params)
    assert inputs == ["datasets/simple/human_train", "stages/pretrain/simple", "datasets/simple/human_raw"]
    assert finetune.STAGE.outputs(params) == ["stages/finetune/simple"]
    # the declared paths (and so dvc.yaml) do not change with the seeds or methods enumerated
    other = open_training_project(root, "train.seeds=[0, 1, 2]", "train.methods=[bc]").params
    assert finetune.STAGE.outputs(other) == ["stages/finetune/simple"]
    assert "stages/pretrain/simple" in finetune.STAGE.inputs(other)


def test_finetune_starts_from_pretrain_and_trains_every_method(tmp_path):
    root = make_training_project(tmp_path / "p")
    project = open_training_project(root, "train.seeds=[0]", "train.finetune.learning_rate=1e-9")
    assert run_stage(project, "pretrain").status == "ran"
    assert run_stage(project, "finetune").status == "ran"
    for method in ("bc", "bojarski", "pfeiffer", "bc_human_only"):
        tuned = load_checkpoint(root / f"stages/finetune/simple/{method}/seed-0", method)
        assert tuned.method == method
    # with a vanishing learning rate, fine-tuned weights stay at the pretrained ones (Adam moves
    # each weight by at most ~lr per step), and they keep the pretrain normalisation stats
    pre = load_checkpoint(root / "stages/pretrain/simple/bc/seed-0")
    tuned = load_checkpoint(root / "stages/finetune/simple/bc/seed-0")
    for (name, a), b in zip(pre.model.state_dict().items(), tuned.model.state_dict().values()):
        assert torch.allclose(a, b, atol=1e-6), name
    assert tuned.stats == pre.stats
    # the ablation did not start from pretrain
    scratch = load_checkpoint(root / "stages/finetune/simple/bc_human_only/seed-0")
    assert not torch.allclose(scratch.model.head.weight, pre.model.head.weight, atol=1e-3)


def test_finetune_trains_every_method_on_the_demos_and_their_mirror_images(tmp_path):
    root = make_training_project(tmp_path / "p")
    rows = {}
    for mirror in ("false", "true"):
        project = open_training_project(root, "train.seeds=[0]", f"train.finetune.mirror={mirror}")
        run_stage(project, "pretrain")
        assert run_stage(project, "finetune").status == "ran"
        for method in ("bc", "bc_human_only", "pfeiffer", "bojarski"):
            extra = json.loads((root / f"stages/finetune/simple/{method}/seed-0/config.json").read_text())["extra"]
            assert extra["mirrored"] is (mirror == "true"), method
            rows[mirror, method] = extra["train_rows"]
    assert rows["false", "bc"] == 18  # 3 episodes of 5, 6 and 7 decision samples
    for method in ("bc", "bc_human_only", "pfeiffer", "bojarski"):
        assert rows["true", method] == 2 * rows["false", method], method
    pretrained = json.loads((root / "stages/pretrain/simple/bc/seed-0/config.json").read_text())
    assert pretrained["extra"]["mirrored"] is False



def test_finetune_draws_one_segmentation_phase_of_each_demonstration_per_epoch(tmp_path):
    root = make_training_project(tmp_path / "p")
    # Two demonstrations, each cut at two phases: episodes of 5 and 6, and of 7 and 8 samples.
    episodes = [replace(ep, metadata=replace(ep.metadata, extra={RAW_EPISODE_INDEX_KEY: i // 2,
                                                                 SEGMENT_PHASE_KEY: i % 2}))
                for i, ep in enumerate(make_episodes("train", 4, 5, ("scripted",)))]
    human_train = root / "datasets/simple/human_train"
    shutil.rmtree(human_train)
    write_dataset(human_train, "test/human_train", 10, KIND_FEATURES["train"](), episodes,
                  provenance={"stage": "test", "params": {}, "git_sha": "0" * 40})
    project = open_training_project(root, "train.seeds=[0]", "train.finetune.mirror=false",
                                    "train.finetune.epochs=3", "train.methods=[bc]")
    run_stage(project, "pretrain")
    assert run_stage(project, "finetune").status == "ran"
    folder = root / "stages/finetune/simple/bc/seed-0"
    with open(folder / "log.csv") as handle:
        samples = [int(row["samples"]) for row in csv.DictReader(handle)]
    assert len(samples) == 3 and set(samples) <= {5 + 7, 5 + 8, 6 + 7, 6 + 8}
    assert json.loads((folder / "config.json").read_text())["extra"]["train_rows"] == 26
