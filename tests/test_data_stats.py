"""stats.json against recomputed statistics, validate_dataset, and stage provenance (bcnav_pipeline.data)."""

from __future__ import annotations

import json
from types import SimpleNamespace

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from data_factories import make_dataset

from bcnav_pipeline.config import Params
from bcnav_pipeline.constants import OBS_LIDAR, OBS_STATE
from bcnav_pipeline.data import (
    check_stats,
    read_episodes,
    recompute_stats,
    stage_provenance,
    validate_dataset,
)


def test_recomputed_stats_match_numpy_over_all_frames(tmp_path):
    root = make_dataset(tmp_path / "ds", "raw", num_episodes=3, num_frames=5)
    stats = recompute_stats(root)
    lidar = np.concatenate([e.frames[OBS_LIDAR] for e in read_episodes(root)])
    np.testing.assert_allclose(stats[OBS_LIDAR]["mean"], lidar.mean(axis=0), rtol=1e-5)
    np.testing.assert_allclose(stats[OBS_LIDAR]["std"], lidar.std(axis=0), rtol=1e-4)
    np.testing.assert_array_equal(stats[OBS_LIDAR]["min"], lidar.min(axis=0))
    assert int(stats[OBS_LIDAR]["count"][0]) == 5 + 6 + 7
    assert {"timestamp", "frame_index", "index", "episode_index", "task_index"} <= set(stats)


@pytest.mark.parametrize("kind", ["raw", "decision", "train"])
def test_a_fresh_dataset_of_each_kind_is_valid(tmp_path, kind):
    root = make_dataset(tmp_path / kind, kind, num_episodes=2, num_frames=3)
    assert validate_dataset(root) == []


def test_tampered_stats_are_found_and_recompute_repairs_them(tmp_path):
    root = make_dataset(tmp_path / "ds", "raw", num_episodes=2, num_frames=4)
    path = root / "meta" / "stats.json"
    stats = json.loads(path.read_text())
    stats[OBS_STATE]["mean"][1] += 0.5
    del stats[OBS_LIDAR]
    path.write_text(json.dumps(stats))

    problems = check_stats(root)
    assert problems == [
        "stats['observation.lidar']: missing from meta/stats.json",
        "stats['observation.state']: stored mean differ from recomputed (max |diff| 0.5)",
    ]
    recompute_stats(root, write=True)
    assert check_stats(root) == []


def test_validate_reports_missing_episode_metadata_and_wrong_totals(tmp_path):
    root = make_dataset(tmp_path / "ds", "decision", num_episodes=2, num_frames=3)
    episodes_file = next((root / "meta" / "episodes").rglob("*.parquet"))
    table = pq.read_table(episodes_file)
    pq.write_table(table.drop_columns(["bcnav/world", "bcnav/goal"]), episodes_file)
    info_path = root / "meta" / "info.json"
    info = json.loads(info_path.read_text())
    info["total_frames"] += 1
    info_path.write_text(json.dumps(info))

    problems = validate_dataset(root, load_check=False)
    assert "info.json: total_frames is 8, the data has 7 rows" in problems
    assert "episode 0: episode metadata columns missing ['bcnav/world', 'bcnav/goal']" in problems
    assert "episode 1: episode metadata columns missing ['bcnav/world', 'bcnav/goal']" in problems


def test_validate_reports_nan_values_and_non_contiguous_index(tmp_path):
    root = make_dataset(tmp_path / "ds", "raw", num_episodes=1, num_frames=4)
    data_file = next((root / "data").rglob("*.parquet"))
    table = pq.read_table(data_file)
    state = table.column(OBS_STATE).combine_chunks().flatten().to_numpy().copy()
    state[4] = np.nan  # frame 1, y
    index = table.column("index").to_numpy().copy()
    index[3] = 7
    table = table.set_column(
        table.schema.get_field_index(OBS_STATE),
        OBS_STATE,
        pa.FixedSizeListArray.from_arrays(pa.array(state), 3),
    )
    table = table.set_column(table.schema.get_field_index("index"), "index", pa.array(index))
    pq.write_table(table, data_file)

    problems = validate_dataset(root, load_check=False)
    assert "data/: column 'observation.state' has NaN or infinite values (first at row 1)" in problems
    assert "data/: 'index' is not contiguous 0..N-1" in problems


def test_validate_of_a_folder_without_info_json(tmp_path):
    assert validate_dataset(tmp_path) == [f"{tmp_path}: not a LeRobot dataset (no meta/info.json)"]


def test_stage_provenance_names_stage_params_slice_and_git_sha(tmp_path):
    ctx = SimpleNamespace(
        stage=SimpleNamespace(name="segment", params=("segment", "actions.radius_m")),
        params=Params(),
        root=tmp_path,  # not a git repository: the SHA is unknown
    )
    provenance = stage_provenance(ctx, suite="simple")
    assert provenance["stage"] == "segment" and provenance["suite"] == "simple"
    assert provenance["params"] == {"segment": {"displacement_m": 2.0}, "actions.radius_m": 2.0}
    assert "git_sha" in provenance and provenance["git_sha"] is None
    json.dumps(provenance)
