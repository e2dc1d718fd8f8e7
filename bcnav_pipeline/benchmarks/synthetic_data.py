"""Synthetic, learnable training frames with the real keys and shapes: what the training and
evaluation benchmarks train on (the tests use them too).

The targets depend on the inputs, so a working loop lowers the loss: the waypoint class follows
the goal bearing, and (v, omega) follow the goal bearing and the range dead ahead.
"""

from __future__ import annotations

import numpy as np

from bcnav_pipeline.constants import (
    ACTION,
    FRAME_TYPE,
    OBS_BEARING_STACK,
    OBS_DISTANCE_STACK,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_LIDAR_STACK,
    OBS_SEMANTIC,
    OBS_SEMANTIC_STACK,
)


def decision_episodes(
    num_episodes: int,
    samples_per_episode: int,
    *,
    stack_size: int = 2,
    num_segments: int = 72,
    bearing_bins: int = 20,
    num_classes: int = 9,
    seed: int = 0,
) -> list[dict[str, np.ndarray]]:
    """Frames of ``*_train``-like episodes (stacked decision samples)."""
    rng = np.random.default_rng(seed)
    episodes = []
    n, m = samples_per_episode, stack_size
    for _ in range(num_episodes):
        bearing_bin = rng.integers(0, bearing_bins, size=(n, m))
        bearing = np.zeros((n, m, bearing_bins), np.float32)
        np.put_along_axis(bearing, bearing_bin[..., None], 1.0, axis=2)
        action = np.clip(bearing_bin[:, 0] * num_classes // bearing_bins, 0, num_classes - 1)
        episodes.append(
            {
                OBS_LIDAR_STACK: rng.uniform(0.3, 10.0, (n, m, num_segments)).astype(np.float32),
                OBS_SEMANTIC_STACK: (rng.random((n, m, num_segments)) < 0.1).astype(np.float32),
                OBS_BEARING_STACK: bearing,
                OBS_DISTANCE_STACK: rng.uniform(0.0, 20.0, (n, m)).astype(np.float32),
                ACTION: action.reshape(n, 1).astype(np.int64),
                FRAME_TYPE: rng.integers(0, 3, (n, 1)).astype(np.int64),
            }
        )
    return episodes


def control_episodes(
    num_episodes: int,
    frames_per_episode: int,
    *,
    num_beams: int = 72,
    max_speed_mps: float = 1.0,
    max_yaw_rate_radps: float = 1.5,
    seed: int = 0,
) -> list[dict[str, np.ndarray]]:
    """Frames of ``*_raw``-like episodes (10 Hz control frames)."""
    rng = np.random.default_rng(seed)
    episodes = []
    n = frames_per_episode
    for _ in range(num_episodes):
        lidar = rng.uniform(0.3, 10.0, (n, num_beams)).astype(np.float32)
        bearing = rng.uniform(-np.pi, np.pi, n)
        distance = rng.uniform(0.0, 20.0, n)
        omega = np.clip(bearing, -max_yaw_rate_radps, max_yaw_rate_radps)
        v = max_speed_mps * np.clip(lidar[:, 0] / 5.0, 0.0, 1.0)
        episodes.append(
            {
                OBS_LIDAR: lidar,
                OBS_SEMANTIC: (rng.random((n, num_beams)) < 0.1).astype(np.float32),
                OBS_GOAL: np.stack([bearing, distance], axis=1).astype(np.float32),
                ACTION: np.stack([v, omega], axis=1).astype(np.float32),
            }
        )
    return episodes
