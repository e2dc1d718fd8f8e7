"""write_dataset / read_episodes / load_lerobot round trips and input errors (bcnav_pipeline.data)."""

from __future__ import annotations

import json

import numpy as np
import pyarrow.parquet as pq
import pytest
from data_factories import KIND_FEATURES, make_dataset, make_episode, make_episodes, make_metadata

from bcnav_pipeline.constants import (
    ACTION,
    OBS_BEARING_STACK,
    OBS_LIDAR,
    OBS_LIDAR_STACK,
    OBS_STATE,
    WAYPOINT_CLASS,
)
from bcnav_pipeline.data import (
    Episode,
    EpisodeMetadata,
    check_stats,
    dataset_content_hash,
    load_lerobot,
    read_episode_records,
    read_episodes,
    read_provenance,
    train_features,
    validate_dataset,
    write_dataset,
)


@pytest.mark.parametrize("kind", ["raw", "decision", "train"])
def test_round_trip_keeps_frames_metadata_and_task(tmp_path, kind):
    episodes = make_episodes(kind, num_episodes=3, num_frames=4, sources=("planner", "scripted"))
    summary = write_dataset(tmp_path / "ds", "bcnav/rt", 10, KIND_FEATURES[kind](), episodes)

    assert summary.num_episodes == 3
    assert summary.num_frames == 4 + 5 + 6
    assert summary.sources == {"planner": 2, "scripted": 1}
    back = read_episodes(tmp_path / "ds")
    assert len(back) == 3
    for original, loaded in zip(episodes, back, strict=True):
        assert loaded.metadata == original.metadata
        assert set(loaded.frames) == set(original.frames)
        for key, value in original.frames.items():
            assert loaded.frames[key].dtype == value.dtype
            np.testing.assert_array_equal(loaded.frames[key], value)
    assert back[0].task == "navigate to the goal of task t0 in simple_train"
    assert back[1].task == "navigate to a random goal in simple_train"


def test_written_dataset_loads_with_lerobot_offline(tmp_path):
    root = make_dataset(
        tmp_path / "ds", kind="raw", num_episodes=3, num_frames=5, sources=("planner", "teleop")
    )
    episodes = read_episodes(root)

    dataset = load_lerobot(root)
    assert dataset.num_episodes == 3 and len(dataset) == 5 + 6 + 7
    item = dataset[6]  # episode 1, frame 1
    assert int(item["episode_index"]) == 1 and int(item["frame_index"]) == 1
    assert float(item["timestamp"]) == pytest.approx(0.1)
    np.testing.assert_allclose(item[OBS_LIDAR].numpy(), episodes[1].frames[OBS_LIDAR][1])
    assert item["task"] == "navigate to a random goal in simple_train"
    teleop = load_lerobot(root, episode_filter=lambda ep: ep["bcnav/source"] == "teleop")
    assert teleop.episodes == [1]


def test_info_stats_and_provenance_files(tmp_path):
    root = make_dataset(tmp_path / "ds", kind="decision", num_episodes=2, num_frames=3, fps=1)
    info = json.loads((root / "meta" / "info.json").read_text())
    assert info["codebase_version"] == "v3.0"
    assert info["total_episodes"] == 2 and info["total_frames"] == 7 and info["fps"] == 1
    assert info["features"][ACTION] == {"dtype": "int64", "shape": [1], "names": ["waypoint_class"]}
    assert check_stats(root) == []
    stats = json.loads((root / "meta" / "stats.json").read_text())
    states = np.concatenate([e.frames[OBS_STATE] for e in read_episodes(root)])
    np.testing.assert_allclose(stats[OBS_STATE]["mean"], states.mean(axis=0), rtol=1e-5)
    np.testing.assert_allclose(stats[OBS_STATE]["max"], states.max(axis=0), rtol=1e-6)
    provenance = read_provenance(root)
    assert provenance["repo_id"] == "bcnav/test_dataset"
    assert provenance["provenance"]["git_sha"] == "0" * 40
    assert provenance["sources"] == {"planner": 2}


def test_train_features_store_explicit_stacks(tmp_path):
    root = make_dataset(tmp_path / "ds", kind="train", num_episodes=1, num_frames=4)
    episode = read_episodes(root)[0]
    assert episode.frames[OBS_LIDAR_STACK].shape == (4, 2, 72)
    assert load_lerobot(root)[2][OBS_LIDAR_STACK].shape == (2, 72)


def test_one_dim_keys_accept_flat_arrays(tmp_path):
    episode = make_episode("raw", num_frames=4)
    episode.frames[WAYPOINT_CLASS] = np.array([0, 1, 2, 3])
    write_dataset(tmp_path / "ds", "bcnav/flat", 10, KIND_FEATURES["raw"](), [episode])
    np.testing.assert_array_equal(
        read_episodes(tmp_path / "ds")[0].frames[WAYPOINT_CLASS][:, 0], [0, 1, 2, 3]
    )


def _bad_episode(problem: str) -> Episode:
    episode = make_episode("raw", num_frames=5, index=1)
    if problem == "nan":
        episode.frames[OBS_LIDAR][3, 7] = np.nan
    elif problem == "shape":
        episode.frames[OBS_LIDAR] = episode.frames[OBS_LIDAR][:, :70]
    elif problem == "missing":
        del episode.frames[ACTION]
    elif problem == "length":
        episode.frames[ACTION] = episode.frames[ACTION][:4]
    elif problem == "float_class":
        episode.frames[WAYPOINT_CLASS] = episode.frames[WAYPOINT_CLASS].astype(np.float32)
    elif problem == "source":
        episode.metadata = make_metadata(1, source="youtube")
    elif problem == "goal":
        episode.metadata = make_metadata(1, goal=(1.0, float("nan")))
    return episode


@pytest.mark.parametrize(
    ("problem", "message"),
    [
        ("nan", "episode 1: key 'observation.lidar' has a NaN or infinite value at frame 3"),
        ("shape", "episode 1: key 'observation.lidar' has frame shape (70,), expected (72,)"),
        ("missing", "episode 1: missing keys ['action']"),
        ("length", "episode 1: keys have different numbers of frames"),
        ("float_class", "episode 1: key 'waypoint_class' must hold integers"),
        ("source", "episode 1: metadata 'source' is 'youtube'"),
        ("goal", "episode 1: metadata 'goal' (x_m, y_m) must be finite"),
    ],
)
def test_bad_input_is_rejected_before_anything_is_written(tmp_path, problem, message):
    episodes = [make_episode("raw", num_frames=5, index=0), _bad_episode(problem)]
    with pytest.raises(ValueError) as excinfo:
        write_dataset(tmp_path / "ds", "bcnav/bad", 10, KIND_FEATURES["raw"](), episodes)
    assert message in str(excinfo.value)
    assert not (tmp_path / "ds").exists()


def test_metadata_from_dict_names_missing_fields():
    data = make_metadata(0).to_dict()
    del data["seed"]
    with pytest.raises(ValueError, match=r"episode 4: metadata is missing \['seed'\]"):
        EpisodeMetadata.from_dict(data, "episode 4")


def test_refuses_to_overwrite_a_non_empty_folder_but_accepts_an_empty_one(tmp_path):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("x")
    with pytest.raises(ValueError, match="exists and is not empty"):
        write_dataset(tmp_path / "full", "bcnav/x", 10, KIND_FEATURES["raw"](), make_episodes("raw", 1))
    assert (tmp_path / "full" / "keep.txt").read_text() == "x"
    (tmp_path / "empty").mkdir()
    write_dataset(tmp_path / "empty", "bcnav/x", 10, KIND_FEATURES["raw"](), make_episodes("raw", 1))
    assert len(read_episode_records(tmp_path / "empty")) == 1


def test_content_hash_is_stable_and_sensitive(tmp_path):
    features = KIND_FEATURES["raw"]()
    write_dataset(tmp_path / "a", "bcnav/a", 10, features, make_episodes("raw", 2), provenance={"t": 1})
    write_dataset(tmp_path / "b", "bcnav/b", 10, features, make_episodes("raw", 2), provenance={"t": 2})
    assert dataset_content_hash(tmp_path / "a") == dataset_content_hash(tmp_path / "b")

    changed = make_episodes("raw", 2)
    changed[1].frames[OBS_LIDAR][0, 0] += 1.0
    write_dataset(tmp_path / "c", "bcnav/c", 10, features, changed)
    assert dataset_content_hash(tmp_path / "c") != dataset_content_hash(tmp_path / "a")

    relabelled = make_episodes("raw", 2)
    relabelled[0].metadata = make_metadata(0, seed=7)
    write_dataset(tmp_path / "d", "bcnav/d", 10, features, relabelled)
    assert dataset_content_hash(tmp_path / "d") != dataset_content_hash(tmp_path / "a")


def test_read_episodes_selects_episodes_and_keys(tmp_path):
    root = make_dataset(tmp_path / "ds", kind="raw", num_episodes=3, num_frames=2)
    picked = read_episodes(root, episodes=[2], keys=[OBS_STATE])
    assert len(picked) == 1 and list(picked[0].frames) == [OBS_STATE]
    assert picked[0].frames[OBS_STATE].shape == (4, 3)
    assert picked[0].metadata.extra == {"episode": 2, "note": "synthetic"}
    with pytest.raises(ValueError, match="unknown feature keys"):
        read_episodes(root, keys=["observation.camera"])


def test_an_empty_episode_list_is_an_error(tmp_path):
    with pytest.raises(ValueError, match="no episodes to write"):
        write_dataset(tmp_path / "ds", "bcnav/empty", 10, KIND_FEATURES["raw"](), [])
    assert not (tmp_path / "ds").exists()


def test_one_frame_episodes_of_the_train_features_write_and_load(tmp_path):
    from lerobot.datasets import LeRobotDataset

    features = train_features(stack_size=2, bearing_bins=20)
    lengths = [1, 3, 1]  # 1-frame episodes first, between and after longer ones
    episodes = [make_episode("train", n, index=i) for i, n in enumerate(lengths)]
    write_dataset(tmp_path / "ds", "bcnav/one_frame", 10, features, episodes)
    write_dataset(tmp_path / "long", "bcnav/long", 10, features, make_episodes("train", 2, num_frames=3))

    dataset = LeRobotDataset("bcnav/one_frame", root=tmp_path / "ds", video_backend="pyav")
    assert dataset.num_episodes == 3 and len(dataset) == 5
    item = dataset[4]  # episode 2, its only frame
    assert int(item["episode_index"]) == 2 and int(item["frame_index"]) == 0
    np.testing.assert_array_equal(item[OBS_LIDAR_STACK].numpy(), episodes[2].frames[OBS_LIDAR_STACK][0])
    assert tuple(item[OBS_BEARING_STACK].shape) == (2, 20)
    # stats.json keeps LeRobot's multi-frame shapes: (72,) for the (2, 72) stacks.
    long_stats = json.loads((tmp_path / "long" / "meta" / "stats.json").read_text())
    stats = json.loads((tmp_path / "ds" / "meta" / "stats.json").read_text())
    shapes = {k: {n: np.shape(v) for n, v in ft.items()} for k, ft in stats.items()}
    assert shapes == {k: {n: np.shape(v) for n, v in ft.items()} for k, ft in long_stats.items()}
    assert shapes[OBS_LIDAR_STACK]["mean"] == (72,) and stats[OBS_LIDAR_STACK]["count"] == [5]
    rows = np.concatenate([e.frames[OBS_LIDAR_STACK].reshape(-1, 72) for e in episodes])
    np.testing.assert_allclose(stats[OBS_LIDAR_STACK]["mean"], rows.mean(axis=0), rtol=1e-5)
    np.testing.assert_array_equal(stats[OBS_LIDAR_STACK]["max"], rows.max(axis=0))
    np.testing.assert_allclose(dataset.meta.stats[OBS_LIDAR_STACK]["std"], rows.std(axis=0), rtol=1e-4)
    episode_table = pq.read_table(next((tmp_path / "ds" / "meta" / "episodes").rglob("*.parquet")))
    assert episode_table.column(f"stats/{OBS_LIDAR_STACK}/count").to_pylist() == [[1], [3], [1]]
    assert [len(m) for m in episode_table.column(f"stats/{OBS_LIDAR_STACK}/mean").to_pylist()] == [72] * 3
    assert check_stats(tmp_path / "ds") == []
    assert validate_dataset(tmp_path / "ds") == []
