"""LeRobot's per-episode table (``meta/episodes/chunk-*/file-*.parquet``) with bcnav's columns.

A row holds what ``LeRobotDatasetMetadata.save_episode`` records for an episode, in its column
order: ``episode_index``, ``tasks``, ``length``, the frame placement (``data/chunk_index``,
``data/file_index``, ``dataset_from_index``, ``dataset_to_index``), the episode's statistics
flattened as ``stats/<key>/<name>``, and the table's own ``meta/episodes/chunk_index`` and
``meta/episodes/file_index``. The episode metadata follows as ``bcnav/*`` columns
(:mod:`bcnav_pipeline.data.layout`). Rows are kept in memory and written once, so the table
gets its arrow types from all rows together (LeRobot infers them per flushed batch of rows).

A new file starts every ``data_files_size_in_mb / mean row size`` rows, the row size measured
in memory (uncompressed, so files stay below the limit); LeRobot's recorder decides from the
growing file's size on disk, so the two may split a very large table at different rows.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .episode import EpisodeMetadata
from .layout import COL_EXTRA, COL_GOAL, COL_SEED, COL_SOURCE, COL_START, COL_TASK_ID, COL_WORLD

#: The table's own placement columns, written after the statistics.
TABLE_PLACEMENT_KEYS = ("meta/episodes/chunk_index", "meta/episodes/file_index")


class EpisodeTable:
    """Collects one row per episode and writes the table for the dataset ``meta`` describes
    (its ``root``, ``chunks_size`` and ``data_files_size_in_mb`` are read)."""

    def __init__(self, meta: Any) -> None:
        self._meta = meta
        self._columns: dict[str, list[Any]] = {}
        self._metadata: list[EpisodeMetadata] = []

    def add(
        self,
        episode_index: int,
        tasks: list[str],
        placement: dict[str, int],
        stats: dict[str, dict[str, np.ndarray]],
        metadata: EpisodeMetadata,
    ) -> None:
        """Add the row of one episode; ``placement`` is :meth:`FrameFiles.append`'s answer."""
        from lerobot.utils.utils import flatten_dict

        row = {
            "episode_index": episode_index,
            "tasks": list(tasks),
            "length": placement["dataset_to_index"] - placement["dataset_from_index"],
            **placement,
            **flatten_dict({"stats": stats}),
        }
        if self._columns and list(row) != list(self._columns):
            raise ValueError(f"episode {episode_index}: statistics differ in keys from episode 0")
        for key, value in row.items():
            column = self._columns.setdefault(key, [])
            column.append(value.tolist() if isinstance(value, np.ndarray) else value)
        self._metadata.append(metadata)

    def write(self) -> list[Path]:
        """Write the table's files; returns their paths."""
        from lerobot.datasets.utils import DEFAULT_EPISODES_PATH, update_chunk_file_indices

        table = pa.Table.from_pydict(self._columns)
        limit_bytes = self._meta.data_files_size_in_mb * 1024**2
        row_bytes = max(table.nbytes / max(table.num_rows, 1), 1.0)
        rows_per_file = max(1, int(limit_bytes // row_bytes))
        paths = []
        chunk_index, file_index = 0, 0
        for start in range(0, table.num_rows, rows_per_file):
            part = table.slice(start, rows_per_file)
            for key, value in zip(TABLE_PLACEMENT_KEYS, (chunk_index, file_index), strict=True):
                part = part.append_column(key, pa.array([value] * part.num_rows, pa.int64()))
            for name, column in _metadata_columns(self._metadata[start : start + part.num_rows]).items():
                part = part.append_column(name, column)
            path = Path(self._meta.root) / DEFAULT_EPISODES_PATH.format(
                chunk_index=chunk_index, file_index=file_index
            )
            path.parent.mkdir(parents=True, exist_ok=True)
            pq.write_table(part, path, compression="snappy")
            paths.append(path)
            chunk_index, file_index = update_chunk_file_indices(
                chunk_index, file_index, self._meta.chunks_size
            )
        return paths


def _metadata_columns(metas: list[EpisodeMetadata]) -> dict[str, pa.Array]:
    """The ``bcnav/*`` columns of ``metas``' rows."""
    return {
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
