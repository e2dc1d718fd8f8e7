"""write_dataset against LeRobot's own recorder (add_frame / save_episode / finalize): the same
files, and ``LeRobotDataset(repo_id, root=...)`` reads back the same frames, statistics, tasks
and per-episode table, bcnav's metadata columns included (bcnav_pipeline.data.writer).

One difference is by design: the recorder computes the statistics of ``timestamp`` from the
float64 values ``frame_index / fps`` before they are stored as float32; write_dataset computes
them from the stored float32 values (so ``check_stats`` can recompute them exactly). Those
agree to float32 rounding; everything else is compared exactly.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
from data_factories import KIND_FEATURES, make_episode
from lerobot_recorder import write_with_lerobot_recorder

from bcnav_pipeline.benchmarks.data import rollout_like_episodes
from bcnav_pipeline.data import check_stats, validate_dataset, write_dataset
from bcnav_pipeline.data.layout import data_files, episode_files
from bcnav_pipeline.data.stats import QUANTILE_BINS, is_quantile
from bcnav_pipeline.data.writer import UntestedLeRobotError, check_lerobot_version
from bcnav_pipeline.evaluation.episodes import ROLLOUT_FEATURES

#: Statistics the recorder computes from float64 values (see the module docstring).
FLOAT64_IN_RECORDER = ("timestamp",)
REPO_ID = "bcnav/oracle"


def _load(root: Path):
    from lerobot.datasets import LeRobotDataset

    return LeRobotDataset(REPO_ID, root=root, video_backend="pyav")


def _assert_same_statistic(
    ours: object, reference: object, key: str, name: str, timestamp_span_s: float
) -> None:
    """Exactly equal, except the statistics of :data:`FLOAT64_IN_RECORDER`: to float32 rounding,
    and for quantiles, which rounding can move into a neighbouring histogram bin, to two bins."""
    ours, reference = np.asarray(ours), np.asarray(reference)
    if key not in FLOAT64_IN_RECORDER:
        np.testing.assert_array_equal(ours, reference, err_msg=f"{name} of {key}")
        return
    atol = 2 * timestamp_span_s / QUANTILE_BINS if is_quantile(name) else 1e-9
    np.testing.assert_allclose(ours, reference, rtol=1e-6, atol=atol, err_msg=f"{name} of {key}")


def _assert_same_files(ours: Path, reference: Path) -> None:
    """Same frame files (names, schema incl. ``huggingface`` metadata, one row group per
    episode, values) and the same tasks file."""
    names = [[p.relative_to(root) for p in data_files(root)] for root in (ours, reference)]
    assert names[0] == names[1]
    for ours_file, reference_file in zip(data_files(ours), data_files(reference), strict=True):
        ours_pf, reference_pf = pq.ParquetFile(ours_file), pq.ParquetFile(reference_file)
        assert ours_pf.schema_arrow.equals(reference_pf.schema_arrow)
        hf_metadata = [json.loads(pf.schema_arrow.metadata[b"huggingface"]) for pf in (ours_pf, reference_pf)]
        for metadata in hf_metadata:  # the recorder's datasets.Dataset.map sets a random one
            metadata.pop("fingerprint", None)
        assert hf_metadata[0] == hf_metadata[1]
        assert ours_pf.metadata.num_row_groups == reference_pf.metadata.num_row_groups
        assert ours_pf.read().equals(reference_pf.read())
    tasks = [pq.read_table(root / "meta" / "tasks.parquet") for root in (ours, reference)]
    assert tasks[0].equals(tasks[1], check_metadata=True)


def _episode_table(root: Path) -> pa.Table:
    return pa.concat_tables([pq.read_table(path) for path in episode_files(root)])


def _assert_reads_back_the_same(ours: Path, reference: Path, same_episode_files: bool = True) -> None:
    _assert_same_files(ours, reference)
    mine, theirs = _load(ours), _load(reference)
    assert (mine.num_episodes, len(mine)) == (theirs.num_episodes, len(theirs))
    assert mine.meta.info.to_dict() == theirs.meta.info.to_dict()
    assert mine.meta.tasks.equals(theirs.meta.tasks)
    assert mine.hf_dataset.with_format("arrow")[:].equals(theirs.hf_dataset.with_format("arrow")[:])
    for index in range(len(mine)):
        item, expected = mine[index], theirs[index]
        assert list(item) == list(expected)
        for key, value in expected.items():
            if isinstance(value, torch.Tensor):
                assert item[key].dtype == value.dtype and torch.equal(item[key], value), (index, key)
            else:
                assert item[key] == value, (index, key)
    assert set(mine.meta.stats) == set(theirs.meta.stats)
    span_s = float(theirs.meta.stats["timestamp"]["max"][0])
    for key, stats in theirs.meta.stats.items():
        assert list(mine.meta.stats[key]) == list(stats), key
        for name, value in stats.items():
            _assert_same_statistic(mine.meta.stats[key][name], value, key, name, span_s)
    # the episode table as LeRobot loads it (no statistics; bcnav/* columns included) ...
    placement = ("meta/episodes/chunk_index", "meta/episodes/file_index")
    loaded = [ds.meta.episodes.to_list() for ds in (mine, theirs)]
    if not same_episode_files:  # the table itself may roll over to a new file elsewhere
        loaded = [[{k: v for k, v in row.items() if k not in placement} for row in rows] for rows in loaded]
    assert [list(row) for row in loaded[0]] == [list(row) for row in loaded[1]]
    assert any(name.startswith("bcnav/") for name in loaded[0][0])
    assert loaded[0] == loaded[1]
    # ... and every per-episode statistic in it
    tables = [_episode_table(root) for root in (ours, reference)]
    assert sorted(tables[0].column_names) == sorted(tables[1].column_names)
    for name in tables[1].column_names:
        if name.startswith("stats/"):
            _, key, statistic = name.split("/")
            values = [table[name].to_pylist() for table in tables]
            _assert_same_statistic(values[0], values[1], key, statistic, span_s)
    assert validate_dataset(ours) == []
    assert check_stats(ours) == []


def _write_both(tmp_path: Path, features: dict, episodes: list) -> tuple[Path, Path]:
    write_dataset(tmp_path / "ours", REPO_ID, 10, features, episodes)
    write_with_lerobot_recorder(tmp_path / "recorder", REPO_ID, 10, features, episodes)
    return tmp_path / "ours", tmp_path / "recorder"


@pytest.mark.parametrize("kind", ["raw", "decision"])
def test_reads_back_what_lerobots_recorder_writes(tmp_path, kind):
    lengths = [1, 4, 7, 1, 2, 5]  # one-frame episodes first and between: LeRobot's basic-stats branch
    sources = ("planner", "teleop")
    episodes = [make_episode(kind, n, index=i, source=sources[i % 2]) for i, n in enumerate(lengths)]
    episodes[2].task = "drive around the crates"  # an explicit task, besides the derived ones
    _assert_reads_back_the_same(*_write_both(tmp_path, KIND_FEATURES[kind](), episodes))


def test_rollout_episodes_read_back_like_the_recorders(tmp_path):
    lengths = np.array([3, 12, 1, 8, 20, 5, 9, 2, 15, 6, 4, 11])
    episodes = rollout_like_episodes(lengths, seed=1)
    _assert_reads_back_the_same(*_write_both(tmp_path, ROLLOUT_FEATURES, episodes))


def test_one_frame_episodes_of_stacked_features_get_the_multi_frame_statistics_shape(tmp_path, monkeypatch):
    """LeRobot 0.6.1's recorder cannot save a one-frame episode of a (2, 72) feature after a
    longer one (its statistics keep the (2, 72) shape); write_dataset reduces it like a longer
    episode, which is the recorder's result once its statistics are bcnav's ``episode_stats``
    (LeRobot's own for every longer episode, so the 3- and 2-frame ones check the stacked
    features against the plain recorder)."""
    from lerobot.datasets import dataset_writer

    from bcnav_pipeline.data.stats import episode_stats

    features = KIND_FEATURES["train"]()
    episodes = [make_episode("train", n, index=i) for i, n in enumerate([3, 1, 2])]
    with pytest.raises((ValueError, pa.ArrowInvalid)):
        write_with_lerobot_recorder(tmp_path / "plain", REPO_ID, 10, features, episodes)
    monkeypatch.setattr(dataset_writer, "compute_episode_stats", episode_stats)
    _assert_reads_back_the_same(*_write_both(tmp_path, features, episodes))


def test_a_dataset_of_one_one_frame_episode(tmp_path):
    _assert_reads_back_the_same(*_write_both(tmp_path, KIND_FEATURES["raw"](), [make_episode("raw", 1)]))


def test_frame_files_and_episode_table_roll_over(tmp_path, monkeypatch):
    from lerobot.datasets import feature_utils

    monkeypatch.setattr(feature_utils, "DEFAULT_DATA_FILE_SIZE_IN_MB", 0.01)  # ~10 kB per file
    ours, reference = _write_both(tmp_path, ROLLOUT_FEATURES, rollout_like_episodes(np.full(16, 40), seed=3))

    assert len(data_files(ours)) > 3 and len(episode_files(ours)) > 1
    _assert_reads_back_the_same(ours, reference, same_episode_files=False)


def test_an_untested_lerobot_version_is_refused_before_anything_is_written(tmp_path, monkeypatch):
    expected = r"tested with lerobot 0\.6\.1, but lerobot 0\.7\.0 is installed"
    with pytest.raises(UntestedLeRobotError, match=expected):
        check_lerobot_version("0.7.0")
    check_lerobot_version("0.6.1")

    from importlib import metadata

    monkeypatch.setattr(metadata, "version", lambda name: "0.5.3" if name == "lerobot" else "0")
    with pytest.raises(UntestedLeRobotError, match=r"lerobot 0\.5\.3 is installed"):
        write_dataset(tmp_path / "ds", REPO_ID, 10, ROLLOUT_FEATURES, rollout_like_episodes(np.array([3])))
    assert not (tmp_path / "ds").exists()
