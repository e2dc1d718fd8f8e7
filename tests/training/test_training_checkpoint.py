"""Checkpoints: files, exact reproduction of outputs, clear errors for wrong method/shape."""

from __future__ import annotations

import json

import pytest
import torch

from bcnav_pipeline.benchmarks.synthetic_data import control_episodes, decision_episodes
from bcnav_pipeline.policies import default_config, make_policy
from bcnav_pipeline.policies.bc.configuration_bc import BCConfig
from bcnav_pipeline.training import (
    CheckpointError,
    LoopSettings,
    load_checkpoint,
    load_weights_into,
    save_checkpoint,
    table_from_frames,
    train_method,
)


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    """One trained run of each method: {method: (folder, policy, table)}."""
    root = tmp_path_factory.mktemp("runs")
    decision = table_from_frames(decision_episodes(3, 8))
    control = table_from_frames(control_episodes(3, 10))
    out = {}
    for method, table in (("bc", decision), ("pfeiffer", control), ("bojarski", control)):
        result = train_method(method, table, LoopSettings(epochs=1), root / method)
        out[method] = (root / method, result.policy, table)
    return out


def test_checkpoint_files(trained):
    folder, policy, _ = trained["bc"]
    names = {p.name for p in folder.iterdir()}
    assert {"model.safetensors", "config.json", "stats.json", "training_state.pt", "log.csv"} <= names
    meta = json.loads((folder / "config.json").read_text())
    assert meta["method"] == "bc" and meta["epochs_done"] == 1
    assert meta["config"] == BCConfig().to_dict()
    assert meta["parameter_count"] == 22467
    stats = json.loads((folder / "stats.json").read_text())
    assert stats == policy.stats and set(stats["observation.lidar_stack"]) == {"mean", "std"}


def test_saving_the_same_weights_gives_the_same_bytes(trained, tmp_path):
    _, policy, _ = trained["bc"]
    files = set()
    for k in range(8):
        save_checkpoint(tmp_path / str(k), policy, epochs_done=1)
        files.add(b"".join((tmp_path / str(k) / name).read_bytes()
                           for name in ("model.safetensors", "config.json", "stats.json")))
    assert len(files) == 1


@pytest.mark.parametrize("method", ["bc", "pfeiffer", "bojarski"])
def test_loaded_checkpoint_reproduces_outputs_exactly(trained, method):
    folder, policy, table = trained[method]
    from bcnav_pipeline.training.run_one import prepare_table

    columns = prepare_table(method, policy.config, table).columns
    loaded = load_checkpoint(folder, expected_method=method)
    policy.eval()
    with torch.no_grad():
        inputs = policy.processor.inputs(columns)
        assert torch.equal(loaded(*loaded.processor.inputs(columns)), policy(*inputs))
    assert torch.equal(loaded.predict(columns), policy.predict(columns))


def test_wrong_method_is_a_clear_error(trained):
    folder, _, _ = trained["pfeiffer"]
    with pytest.raises(CheckpointError, match="checkpoint is of method 'pfeiffer', expected 'bc'"):
        load_checkpoint(folder, expected_method="bc")
    bc = make_policy("bc", default_config("bc"), stats={})
    with pytest.raises(CheckpointError, match="cannot initialise 'bc'"):
        load_weights_into(bc, folder)


def test_wrong_shape_is_a_clear_error(trained, tmp_path):
    folder, _, _ = trained["bc"]
    wider = make_policy("bc", BCConfig(conv_units=32), stats={})
    with pytest.raises(CheckpointError, match=r"weight 'conv.weight' has shape \(64, 4, 5\)"):
        load_weights_into(wider, folder)
    # a config.json edited to disagree with the weights
    import shutil

    broken = tmp_path / "broken"
    shutil.copytree(folder, broken)
    meta = json.loads((broken / "config.json").read_text())
    meta["config"]["num_classes"] = 5
    (broken / "config.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match=r"weight 'head.weight' has shape \(9, 2346\).*\(5, 2346\)"):
        load_checkpoint(broken)


def test_missing_or_foreign_folder_is_a_clear_error(tmp_path):
    with pytest.raises(CheckpointError, match="not a checkpoint \\(no config.json\\)"):
        load_checkpoint(tmp_path)
    (tmp_path / "config.json").write_text('{"format": "other"}')
    with pytest.raises(CheckpointError, match="not a bcnav-policy checkpoint"):
        load_checkpoint(tmp_path)


def test_bc_human_only_can_start_from_a_bc_checkpoint_of_the_same_shape(trained):
    folder, policy, _ = trained["bc"]
    fresh = make_policy("bc", BCConfig(), stats=policy.stats)
    load_weights_into(fresh, folder)
    assert all(torch.equal(a, b) for a, b in zip(fresh.parameters(), policy.parameters()))


def test_save_then_load_round_trip(tmp_path):
    torch.manual_seed(0)
    policy = make_policy("pfeiffer", default_config("pfeiffer"), stats={"x": {"mean": [1.5]}})
    save_checkpoint(tmp_path, policy, epochs_done=0)
    loaded = load_checkpoint(tmp_path)
    assert loaded.method == "pfeiffer" and loaded.stats == {"x": {"mean": [1.5]}}
    assert not (tmp_path / "training_state.pt").exists()
    x = torch.rand(5, 38)
    assert torch.equal(loaded(x), policy.eval()(x))


def test_the_same_weights_give_the_same_bytes(tmp_path) -> None:
    torch.manual_seed(0)
    policy = make_policy("bc", default_config("bc"), stats={})
    files = [save_checkpoint(tmp_path / f"c{k}", policy, epochs_done=1) / "model.safetensors"
             for k in range(8)]
    assert len({path.read_bytes() for path in files}) == 1
