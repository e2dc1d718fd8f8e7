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
from bcnav_pipeline.constants import OBS_LIDAR, OBS_LIDAR_STACK, OBS_STATE
from bcnav_pipeline.data import (
    check_stats,
    read_episodes,
    recompute_stats,
    stage_provenance,
    train_features,
    validate_dataset,
)
from bcnav_pipeline.data.reader import column_to_numpy, read_episode_records, read_features, read_frame_table
from bcnav_pipeline.data.stats import QUANTILE_BINS, episode_stats, load_stored_stats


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


def test_stage_provenance_names_stage_and_params_slice_only(tmp_path):
    ctx = SimpleNamespace(
        stage=SimpleNamespace(name="segment", params=("segment", "actions.radius_m")),
        params=Params(),
        root=tmp_path,
    )
    provenance = stage_provenance(ctx, suite="simple")
    assert provenance["stage"] == "segment" and provenance["suite"] == "simple"
    assert provenance["params"] == {"segment": {"displacement_m": 2.0, "all_phases": True},
                                    "actions.radius_m": 2.0}
    assert "git_sha" not in provenance  # a fact of the run (run.json), not of the data
    json.dumps(provenance)


def test_episode_stats_docstring_example_holds():
    import doctest

    import bcnav_pipeline.data.stats as stats_module

    result = doctest.testmod(stats_module)
    assert result.attempted > 0 and result.failed == 0


def test_one_frame_episode_stats_have_the_multi_frame_shapes():
    features = train_features(stack_size=2, bearing_bins=20)
    rng = np.random.default_rng(3)
    one = {OBS_LIDAR_STACK: rng.uniform(0, 10, (1, 2, 72)).astype(np.float32)}
    three = {OBS_LIDAR_STACK: rng.uniform(0, 10, (3, 2, 72)).astype(np.float32)}
    stats_one = episode_stats(one, features)[OBS_LIDAR_STACK]
    stats_three = episode_stats(three, features)[OBS_LIDAR_STACK]
    assert {n: v.shape for n, v in stats_one.items()} == {n: v.shape for n, v in stats_three.items()}
    assert stats_one["mean"].shape == (72,) and stats_one["count"].tolist() == [1]
    rows = one[OBS_LIDAR_STACK].reshape(2, 72)
    np.testing.assert_allclose(stats_one["mean"], rows.mean(axis=0), rtol=1e-6)
    np.testing.assert_array_equal(stats_one["min"], rows.min(axis=0))
    # LeRobot's own convention for longer episodes: pooled over frames and stack rows.
    np.testing.assert_allclose(
        stats_three["mean"], three[OBS_LIDAR_STACK].reshape(6, 72).mean(axis=0), rtol=1e-6
    )
    assert stats_three["count"].tolist() == [3]


def test_long_fresh_episodes_pass_check_stats_with_the_defaults(tmp_path):
    root = make_dataset(tmp_path / "ds", "raw", num_episodes=3, num_frames=250)
    assert check_stats(root) == []


def _stats_from_float64_timestamps(root):
    """stats.json as LeRobot's add_frame path makes it: timestamps k / fps in float64."""
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.io_utils import write_stats

    features = read_features(root, include_defaults=True)
    table = read_frame_table(root)
    columns = {k: column_to_numpy(table.column(k), ft["shape"]) for k, ft in features.items()}
    columns = {k: v.reshape(len(v)) if features[k]["shape"] == (1,) else v for k, v in columns.items()}
    per_episode = []
    for record in read_episode_records(root):
        rows = slice(record.dataset_from_index, record.dataset_to_index)
        episode = {k: v[rows] for k, v in columns.items()}
        episode["timestamp"] = np.arange(record.length) / 10.0
        per_episode.append(episode_stats(episode, features))
    write_stats(aggregate_stats(per_episode), root)


def test_quantiles_are_compared_within_histogram_bins_and_the_rest_exactly(tmp_path):
    root = make_dataset(tmp_path / "ds", "raw", num_episodes=3, num_frames=250)
    _stats_from_float64_timestamps(root)
    stored, fresh = load_stored_stats(root), recompute_stats(root)
    q_diff = max(abs(float(stored["timestamp"][q][0] - fresh["timestamp"][q][0])) for q in ("q90", "q99"))
    bin_width_s = 25.1 / QUANTILE_BINS  # timestamps span 0 .. 25.1 s
    assert 1e-4 < q_diff < bin_width_s  # values hopped a histogram bin edge
    assert check_stats(root) == []
    assert check_stats(root, quantile_bins=0.0) == [
        f"stats['timestamp']: stored q90, q99 differ from recomputed (max |diff| {q_diff:.3g})"
    ]

    path = root / "meta" / "stats.json"
    stats = json.loads(path.read_text())
    stats["timestamp"]["q50"][0] += 3 * bin_width_s
    stats[OBS_STATE]["mean"][0] *= 1 + 1e-5  # within the former rtol=1e-4
    stats[OBS_STATE]["q10"][1] += 0.5 * 10.0 / QUANTILE_BINS  # within a bin: fine
    stats[OBS_LIDAR]["count"][0] += 1
    path.write_text(json.dumps(stats))
    assert check_stats(root) == [
        "stats['observation.lidar']: stored count differ from recomputed (max |diff| 1)",
        (
            "stats['observation.state']: stored mean differ from recomputed "
            f"(max |diff| {abs(fresh[OBS_STATE]['mean'][0]) * 1e-5:.3g})"
        ),
        f"stats['timestamp']: stored q50 differ from recomputed (max |diff| {3 * bin_width_s:.3g})",
    ]
