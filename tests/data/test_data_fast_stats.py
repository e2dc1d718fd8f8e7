"""fast_episode_stats against LeRobot's own compute_episode_stats, bit for bit
(bcnav_pipeline.data.fast_stats)."""

from __future__ import annotations

import numpy as np
import pytest

from bcnav_pipeline.data.fast_stats import LinspaceRows, fast_episode_stats
from bcnav_pipeline.data.stats import episode_stats

LENGTHS = (1, 2, 3, 5, 10, 99, 100, 101, 259, 4001)


def _column(kind: str, num_frames: int, rng: np.random.Generator) -> np.ndarray:
    """One column of ``kind`` as LeRobot's ``save_episode`` holds it (1-D for shape (1,))."""
    arange = np.arange(num_frames)
    columns = {
        "normal": lambda: rng.normal(0.0, 3.0, (num_frames, 3)).astype(np.float32),
        "constant": lambda: np.full((num_frames, 2), 1.5, np.float32),
        "zeros": lambda: np.zeros((num_frames, 2), np.float32),
        "negative_zeros": lambda: np.full((num_frames, 2), -0.0, np.float32),
        "ties": lambda: rng.integers(0, 3, (num_frames, 2)).astype(np.float32),
        "large_offset": lambda: rng.normal(1e6, 1.0, (num_frames, 1)).astype(np.float32),
        "timestamp": lambda: (arange / 10).astype(np.float32),
        "global_index": lambda: arange + 1_234_567,
        "constant_int": lambda: np.full(num_frames, 7),
        "small_ints": lambda: rng.integers(0, 9, num_frames),
        "stack": lambda: rng.uniform(0.0, 10.0, (num_frames, 2, 5)).astype(np.float32),
    }
    return columns[kind]()


def _feature(values: np.ndarray) -> dict:
    return {"dtype": str(values.dtype), "shape": values.shape[1:] or (1,), "names": None}


def _assert_identical(expected: dict, got: dict) -> None:
    """Same keys in the same order, same dtypes, shapes and bytes."""
    assert list(got) == list(expected)
    for key, stats in expected.items():
        assert list(got[key]) == list(stats), key
        for name, value in stats.items():
            assert got[key][name].dtype == value.dtype, (key, name)
            assert got[key][name].shape == value.shape, (key, name)
            assert got[key][name].tobytes() == value.tobytes(), (key, name, value, got[key][name])


@pytest.mark.parametrize("num_frames", LENGTHS)
@pytest.mark.parametrize(
    "kind",
    ["normal", "constant", "zeros", "negative_zeros", "ties", "large_offset", "timestamp",
     "global_index", "constant_int", "small_ints", "stack"],
)
def test_one_column_matches_lerobot_bit_for_bit(kind, num_frames):
    values = _column(kind, num_frames, np.random.default_rng(num_frames))
    episode, features = {"x": values}, {"x": _feature(values)}
    _assert_identical(episode_stats(episode, features), fast_episode_stats(episode, features))


@pytest.mark.parametrize("num_frames", LENGTHS)
def test_a_rollout_episode_matches_lerobot_bit_for_bit(num_frames):
    rng = np.random.default_rng(7)
    frame_index = np.arange(num_frames)
    episode = {  # LeRobot's buffer order: its own columns first
        "episode_index": np.full(num_frames, 4),
        "frame_index": frame_index,
        "timestamp": (frame_index / 10).astype(np.float32),
        "index": frame_index + 5000,
        "task_index": np.full(num_frames, 2),
        "action": rng.uniform(-1.5, 1.5, (num_frames, 2)).astype(np.float32),
        "observation.lidar_stack": rng.uniform(0.0, 10.0, (num_frames, 2, 72)).astype(np.float32),
        "observation.state": np.cumsum(rng.normal(0.0, 0.05, (num_frames, 3)), axis=0).astype(np.float32),
        "waypoint_class": rng.integers(0, 9, num_frames),
    }
    features = {key: _feature(values) for key, values in episode.items()}
    _assert_identical(episode_stats(episode, features), fast_episode_stats(episode, features))


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_edges_are_numpys_linspace_rows(dtype):
    rng = np.random.default_rng(11)
    for trial in range(50):
        low = rng.normal(0.0, 10.0 ** int(rng.integers(-3, 7)), 4).astype(dtype)
        high = low + np.abs(rng.normal(0.0, 10.0 ** int(rng.integers(-8, 4)), 4)).astype(dtype)
        high[0] = low[0]  # zero width: a zero step for float32
        start, stop = low - 1e-10, high + 1e-10
        expected = np.stack([np.linspace(a, b, 5001) for a, b in zip(start, stop, strict=True)])
        edges = LinspaceRows(start, stop, 5001)
        got = edges.at(np.broadcast_to(np.arange(5001), (4, 5001)))
        assert got.dtype == expected.dtype and got.tobytes() == expected.tobytes(), trial
        probes = (low[:, None] + (high - low)[:, None] * rng.uniform(0.0, 1.0, (4, 6))).astype(dtype)
        probes[:, 0], probes[:, 1], probes[:, 2] = low, high, expected[:, 1234]
        counted = np.count_nonzero(expected[:, None, :] <= probes[:, :, None], axis=-1) - 1
        np.testing.assert_array_equal(edges.last_at_or_below(probes), counted)
