"""The oracle of bcnav's dataset writer: LeRobot's own recorder, frame by frame.

``write_with_lerobot_recorder`` writes episodes with ``LeRobotDataset.create`` /
``add_frame`` / ``save_episode`` / ``finalize`` (nothing skipped) and then adds bcnav's
``bcnav/*`` episode-metadata columns to LeRobot's per-episode table the plain way: read each
file, append the columns, write it back. Slow (LeRobot encodes every frame through
``datasets``); keep the episodes few and short.
"""

from __future__ import annotations

import json
from collections.abc import Iterable
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from bcnav_pipeline.data import Episode, check_episode, task_string
from bcnav_pipeline.data.features import FeatureSpec, normalize_spec
from bcnav_pipeline.data.layout import (
    COL_EXTRA,
    COL_GOAL,
    COL_SEED,
    COL_SOURCE,
    COL_START,
    COL_TASK_ID,
    COL_WORLD,
    episode_files,
)


def write_with_lerobot_recorder(
    root: Path,
    repo_id: str,
    fps: int,
    features: FeatureSpec,
    episodes: Iterable[Episode],
    robot_type: str = "husky",
) -> Path:
    """The dataset LeRobot's recorder writes for ``episodes``, plus bcnav's metadata columns."""
    from lerobot.datasets import LeRobotDataset

    spec = normalize_spec(features)
    episode_list = list(episodes)
    dataset = LeRobotDataset.create(
        repo_id=repo_id, fps=fps, features=spec, root=root, robot_type=robot_type, use_videos=False,
        video_backend="pyav",  # no videos; skips probing torchcodec
    )
    try:
        for index, episode in enumerate(episode_list):
            frames = check_episode(episode, spec, f"episode {index}")
            task = episode.task or task_string(episode.metadata)
            for t in range(episode.num_frames):
                frame = {key: np.array(values[t]) for key, values in frames.items()}
                dataset.add_frame({**frame, "task": task})
            dataset.save_episode()
    finally:
        dataset.finalize()
    _append_metadata_columns(Path(root), episode_list)
    return Path(root)


def _append_metadata_columns(root: Path, episodes: list[Episode]) -> None:
    for path in episode_files(root):
        table = pq.read_table(path)
        metas = [episodes[i].metadata for i in table.column("episode_index").to_pylist()]
        columns = {
            COL_WORLD: pa.array([m.world for m in metas], pa.string()),
            COL_TASK_ID: pa.array([m.task_id for m in metas], pa.string()),
            COL_START: pa.array([list(map(float, m.start)) for m in metas], pa.list_(pa.float64())),
            COL_GOAL: pa.array([list(map(float, m.goal)) for m in metas], pa.list_(pa.float64())),
            COL_SEED: pa.array([m.seed for m in metas], pa.int64()),
            COL_SOURCE: pa.array([m.source for m in metas], pa.string()),
            COL_EXTRA: pa.array(
                [json.dumps(m.extra, sort_keys=True, allow_nan=False) for m in metas], pa.string()
            ),
        }
        for name, column in columns.items():
            table = table.append_column(name, column)
        pq.write_table(table, path, compression="snappy")
