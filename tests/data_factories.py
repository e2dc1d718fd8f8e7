"""Synthetic-data factories for dataset tests: tiny episodes and datasets of each kind.

Usage::

    from data_factories import make_dataset, make_episode
    root = make_dataset(tmp_path / "ds", kind="raw", num_episodes=3, num_frames=8)
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bcnav_pipeline.constants import FRAME_TYPE, NUM_WAYPOINTS
from bcnav_pipeline.data import (
    Episode,
    EpisodeMetadata,
    decision_features,
    raw_features,
    train_features,
    write_dataset,
)

KIND_FEATURES = {
    "raw": lambda: raw_features(num_beams=72),
    "decision": lambda: decision_features(num_beams=72),
    "train": lambda: train_features(stack_size=2, bearing_bins=20),
}


def make_metadata(index: int = 0, source: str = "planner", **overrides: Any) -> EpisodeMetadata:
    values: dict[str, Any] = {
        "world": "simple_train",
        "task_id": f"t{index % 3}" if index % 2 == 0 else None,
        "start": (1.0 + index, 2.0, 0.25 * index),
        "goal": (8.0, 9.0 - index),
        "seed": 100 + index,
        "source": source,
        "extra": {"episode": index, "note": "synthetic"},
    }
    values.update(overrides)
    return EpisodeMetadata(**values)


def make_frames(features: dict, num_frames: int, seed: int = 0) -> dict[str, np.ndarray]:
    """Random frames matching ``features``: floats in [0, 10), ints in the waypoint range."""
    rng = np.random.default_rng(seed)
    frames = {}
    for key, ft in features.items():
        shape = (num_frames, *ft["shape"])
        if ft["dtype"] == "int64":
            high = 3 if key == FRAME_TYPE else NUM_WAYPOINTS
            frames[key] = rng.integers(0, high, size=shape, dtype=np.int64)
        else:
            frames[key] = rng.uniform(0.0, 10.0, size=shape).astype(np.float32)
    return frames


def make_episode(
    kind: str = "raw", num_frames: int = 6, index: int = 0, source: str = "planner", **meta: Any
) -> Episode:
    features = KIND_FEATURES[kind]()
    return Episode(
        frames=make_frames(features, num_frames, seed=index),
        metadata=make_metadata(index, source=source, **meta),
    )


def make_episodes(
    kind: str = "raw", num_episodes: int = 3, num_frames: int = 6, sources: tuple[str, ...] = ("planner",)
) -> list[Episode]:
    return [
        make_episode(kind, num_frames + i, index=i, source=sources[i % len(sources)])
        for i in range(num_episodes)
    ]


def make_dataset(
    root: Path,
    kind: str = "raw",
    num_episodes: int = 3,
    num_frames: int = 6,
    fps: int = 10,
    sources: tuple[str, ...] = ("planner",),
    provenance: dict | None = None,
    repo_id: str = "bcnav/test_dataset",
) -> Path:
    """Write a tiny dataset of ``kind`` at ``root`` and return ``root``."""
    episodes = make_episodes(kind, num_episodes, num_frames, sources)
    write_dataset(
        root,
        repo_id,
        fps,
        KIND_FEATURES[kind](),
        episodes,
        provenance=provenance or {"stage": "test", "params": {"generate": {"seed": 0}}, "git_sha": "0" * 40},
    )
    return Path(root)
