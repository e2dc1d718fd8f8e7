"""The training loop: determinism, learning, resume, logs, validation split, control stacks."""

from __future__ import annotations

import csv

import pytest
import torch

from bcnav_pipeline.benchmarks.synthetic_data import control_episodes, decision_episodes
from bcnav_pipeline.constants import OBS_LIDAR, OBS_LIDAR_STACK
from bcnav_pipeline.training import (
    LoopSettings,
    load_checkpoint,
    split_by_episode,
    stack_within_episodes,
    table_from_frames,
    train_method,
)


@pytest.fixture(scope="module")
def decision_table():
    return table_from_frames(decision_episodes(6, 10))


@pytest.fixture(scope="module")
def control_table():
    return table_from_frames(control_episodes(4, 15))


def weights(policy) -> dict[str, torch.Tensor]:
    return {k: v.clone() for k, v in policy.model.state_dict().items()}


@pytest.mark.parametrize("method", ["bc", "pfeiffer", "bojarski"])
def test_same_seed_gives_identical_weights(method, decision_table, control_table, tmp_path):
    table = decision_table if method == "bc" else control_table
    settings = LoopSettings(epochs=2, batch_size=9, seed=3)
    a = train_method(method, table, settings, tmp_path / "a")
    b = train_method(method, table, settings, tmp_path / "b")
    c = train_method(method, table, LoopSettings(epochs=2, seed=4), tmp_path / "c")
    wa, wb, wc = weights(a.policy), weights(b.policy), weights(c.policy)
    assert all(torch.equal(wa[k], wb[k]) for k in wa)
    assert any(not torch.equal(wa[k], wc[k]) for k in wa)


def test_bc_learns_the_synthetic_rule(tmp_path):
    table = table_from_frames(decision_episodes(8, 15, seed=1))
    result = train_method("bc", table, LoopSettings(epochs=6, learning_rate=3e-3), tmp_path)
    losses = [r.train_loss for r in result.records]
    assert losses[-1] < 0.6 * losses[0]
    assert result.records[-1].train_metrics["accuracy"] > 0.6


def test_log_has_one_row_per_epoch_with_loss_and_accuracy(decision_table, tmp_path):
    train_method("bc", decision_table, LoopSettings(epochs=3), tmp_path, validation_fraction=0.34)
    with open(tmp_path / "log.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert [int(r["epoch"]) for r in rows] == [1, 2, 3]
    for key in ("train_loss", "train_accuracy", "val_loss", "val_accuracy", "samples"):
        assert all(r[key] not in ("", None) for r in rows), key
    assert "seconds" not in rows[0]  # wall-clock time is no part of a checkpoint folder
    # 6 episodes x 10 samples, 2 episodes held out -> 40 training samples per epoch
    assert {int(r["samples"]) for r in rows} == {40}


def test_control_log_reports_mae_in_physical_units(control_table, tmp_path):
    result = train_method("pfeiffer", control_table, LoopSettings(epochs=1), tmp_path)
    assert set(result.records[0].train_metrics) == {"mae_v_mps", "mae_omega_radps"}


def test_cap_on_samples_per_epoch(control_table, tmp_path):
    settings = LoopSettings(epochs=2, max_samples_per_epoch=20)
    result = train_method("bojarski", control_table, settings, tmp_path)
    assert [r.samples for r in result.records] == [20, 20]


def test_resume_reproduces_the_uninterrupted_run(decision_table, tmp_path):
    full = train_method("bc", decision_table, LoopSettings(epochs=4, seed=1), tmp_path / "full")
    part = tmp_path / "part"
    train_method("bc", decision_table, LoopSettings(epochs=2, seed=1), part)
    resumed = train_method("bc", decision_table, LoopSettings(epochs=4, seed=1), part)
    assert resumed.resumed_from_epoch == 2
    assert [r.epoch for r in resumed.records] == [3, 4]
    assert all(torch.equal(v, weights(full.policy)[k]) for k, v in weights(resumed.policy).items())
    with open(part / "log.csv") as handle:
        assert [int(r["epoch"]) for r in csv.DictReader(handle)] == [1, 2, 3, 4]
    assert load_checkpoint(part).model.state_dict().keys() == full.policy.model.state_dict().keys()


def test_resume_ignores_a_checkpoint_of_other_settings(decision_table, tmp_path):
    train_method("bc", decision_table, LoopSettings(epochs=2, seed=1), tmp_path)
    again = train_method("bc", decision_table, LoopSettings(epochs=2, seed=2), tmp_path)
    assert again.resumed_from_epoch == 0 and len(again.records) == 2


def test_split_by_episode_holds_out_whole_episodes():
    ids = torch.tensor([0, 0, 1, 1, 1, 2, 3, 3])
    train, val = split_by_episode(ids, 0.5, seed=0)
    assert len(train) + len(val) == 8
    assert set(ids[train].tolist()).isdisjoint(ids[val].tolist())
    assert len(set(ids[val].tolist())) == 2
    train0, val0 = split_by_episode(ids, 0.0, seed=0)
    assert len(val0) == 0 and len(train0) == 8
    assert torch.equal(split_by_episode(ids, 0.5, seed=0)[1], val)


def test_stack_within_episodes_zero_initialises_each_episode():
    values = torch.tensor([[1.0], [2.0], [3.0], [4.0]])
    ids = torch.tensor([0, 0, 0, 1])
    stacked = stack_within_episodes(values, ids, 3)
    assert stacked.shape == (4, 3, 1)
    assert stacked[..., 0].tolist() == [[1, 0, 0], [2, 1, 0], [3, 2, 1], [4, 0, 0]]


def test_bojarski_trains_on_stacks_of_consecutive_control_frames(control_table, tmp_path):
    from bcnav_pipeline.policies import default_config
    from bcnav_pipeline.training.run_one import prepare_table

    table = prepare_table("bojarski", default_config("bojarski"), control_table)
    lidar, stack = table.columns[OBS_LIDAR], table.columns[OBS_LIDAR_STACK]
    assert stack.shape == (60, 2, 72)
    assert torch.equal(stack[1, 1], lidar[0]) and torch.equal(stack[0, 1], torch.zeros(72))
    assert torch.equal(stack[15, 1], torch.zeros(72))  # first frame of episode 1


def test_empty_data_is_a_clear_error():
    from bcnav_pipeline.training import TrainingDataError

    with pytest.raises(TrainingDataError, match="no frames"):
        table_from_frames([])


def test_the_package_uses_no_private_torch_api():
    import re
    from pathlib import Path

    import bcnav_pipeline

    private = re.compile(r"\btorch\.(_[a-z]\w*|ops\.)")
    root = Path(bcnav_pipeline.__file__).parent
    hits = [f"{path.relative_to(root)}:{number}"
            for path in sorted(root.rglob("*.py"))
            for number, line in enumerate(path.read_text().splitlines(), 1) if private.search(line)]
    assert hits == []
