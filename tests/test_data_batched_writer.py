"""The batched writer against LeRobot's own save_episode path: same dataset, file for file
(bcnav_pipeline.data.batched_writer via write_dataset(writer=...))."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from data_factories import KIND_FEATURES, make_episode

from bcnav_pipeline.benchmarks.data import draw_lengths, rollout_like_episodes
from bcnav_pipeline.constants import OBS_STATE
from bcnav_pipeline.data import check_stats, dataset_content_hash, validate_dataset, write_dataset
from bcnav_pipeline.data.layout import data_files, episode_files
from bcnav_pipeline.evaluation.episodes import ROLLOUT_FEATURES


def _hf_metadata(schema: pa.Schema) -> dict:
    """The ``huggingface`` schema metadata without ``fingerprint``, which LeRobot's plain path
    (``datasets.Dataset.map``) sets to a random value on every write."""
    metadata = json.loads(schema.metadata[b"huggingface"])
    metadata.pop("fingerprint", None)
    return metadata


def _tables(paths: list[Path]) -> pa.Table:
    return pa.concat_tables([pq.read_table(path) for path in paths])


def _assert_same_dataset(new: Path, reference: Path, same_episode_files: bool = True) -> None:
    """Same content hash, stats.json, info.json, tasks, frame files and per-episode table."""
    assert dataset_content_hash(new) == dataset_content_hash(reference)
    for name in ("stats.json", "info.json"):
        assert json.loads((new / "meta" / name).read_text()) == json.loads((reference / "meta" / name).read_text())
    tasks = [pq.read_table(root / "meta" / "tasks.parquet") for root in (new, reference)]
    assert tasks[0].equals(tasks[1], check_metadata=True)
    assert [p.relative_to(new) for p in data_files(new)] == [p.relative_to(reference) for p in data_files(reference)]
    for new_file, reference_file in zip(data_files(new), data_files(reference), strict=True):
        new_pf, reference_pf = pq.ParquetFile(new_file), pq.ParquetFile(reference_file)
        assert new_pf.schema_arrow.equals(reference_pf.schema_arrow)
        assert _hf_metadata(new_pf.schema_arrow) == _hf_metadata(reference_pf.schema_arrow)
        assert new_pf.metadata.num_row_groups == reference_pf.metadata.num_row_groups  # one per episode
        assert new_pf.read().equals(reference_pf.read())
    episodes = [_tables(episode_files(root)) for root in (new, reference)]
    if not same_episode_files:  # the per-episode table may roll over to a new file elsewhere
        episodes = [t.drop_columns(["meta/episodes/chunk_index", "meta/episodes/file_index"]) for t in episodes]
    assert episodes[0].schema.equals(episodes[1].schema)
    assert episodes[0].equals(episodes[1])  # incl. every per-episode stats/... column


def test_rollout_episodes_match_lerobots_save_episode(tmp_path):
    lengths = np.maximum(draw_lengths(250, np.random.default_rng(0)) // 10, 1)
    lengths[[0, 150, 249]] = 1  # one-frame episodes first, between and last
    lengths[7] = 4001  # a time-out
    episodes = rollout_like_episodes(lengths, seed=1)
    write_dataset(tmp_path / "batched", "bcnav/rollouts", 10, ROLLOUT_FEATURES, episodes)
    write_dataset(tmp_path / "lerobot", "bcnav/rollouts", 10, ROLLOUT_FEATURES, episodes, writer="lerobot")

    _assert_same_dataset(tmp_path / "batched", tmp_path / "lerobot")
    assert validate_dataset(tmp_path / "batched") == []
    assert check_stats(tmp_path / "batched") == []


def test_batched_dataset_loads_with_lerobot_offline(tmp_path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    episodes = rollout_like_episodes(np.array([5, 1, 12]), seed=2)
    write_dataset(tmp_path / "ds", "bcnav/rollouts", 10, ROLLOUT_FEATURES, episodes)

    dataset = LeRobotDataset("bcnav/rollouts", root=tmp_path / "ds", video_backend="pyav")
    assert dataset.num_episodes == 3 and len(dataset) == 18
    item = dataset[7]  # episode 2, frame 1
    assert int(item["episode_index"]) == 2 and int(item["frame_index"]) == 1
    assert int(item["index"]) == 7 and float(item["timestamp"]) == pytest.approx(0.1)
    np.testing.assert_array_equal(item[OBS_STATE].numpy(), episodes[2].frames[OBS_STATE][1])
    assert item["task"] == episodes[2].task


@pytest.mark.parametrize("kind", ["raw", "decision", "train"])
def test_every_feature_kind_matches_lerobots_plain_path(tmp_path, kind):
    lengths = [1, 4, 1, 7, 2]  # one-frame episodes: LeRobot's basic-stats branch
    episodes = [make_episode(kind, n, index=i, source=("planner", "teleop")[i % 2]) for i, n in enumerate(lengths)]
    features = KIND_FEATURES[kind]()
    write_dataset(tmp_path / "batched", "bcnav/kind", 10, features, episodes)
    write_dataset(tmp_path / "plain", "bcnav/kind", 10, features, episodes, fast_path=False)

    _assert_same_dataset(tmp_path / "batched", tmp_path / "plain")
    assert validate_dataset(tmp_path / "batched") == []


def test_data_files_roll_over_like_lerobots(tmp_path, monkeypatch):
    from lerobot.datasets import feature_utils

    monkeypatch.setattr(feature_utils, "DEFAULT_DATA_FILE_SIZE_IN_MB", 0.01)  # ~10 kB per file
    episodes = rollout_like_episodes(np.full(40, 60), seed=3)
    write_dataset(tmp_path / "batched", "bcnav/roll", 10, ROLLOUT_FEATURES, episodes)
    write_dataset(tmp_path / "lerobot", "bcnav/roll", 10, ROLLOUT_FEATURES, episodes, writer="lerobot")

    assert len(data_files(tmp_path / "batched")) > 3
    _assert_same_dataset(tmp_path / "batched", tmp_path / "lerobot", same_episode_files=False)
    assert validate_dataset(tmp_path / "batched") == []


def test_an_unknown_writer_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="writer must be one of"):
        write_dataset(tmp_path / "ds", "bcnav/x", 10, ROLLOUT_FEATURES, rollout_like_episodes(np.array([3])),
                      writer="fast")
    assert not (tmp_path / "ds").exists()
