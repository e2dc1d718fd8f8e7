"""The frame parquet files of a LeRobot v3.0 dataset (``data/chunk-*/file-*.parquet``).

They are written as LeRobot 0.6.1's own recorder (``DatasetWriter``) writes them: the arrow
schema ``datasets.Dataset.from_dict`` gives the episode (column order, field types, the
``huggingface`` schema metadata), one row group per episode, snappy with dictionaries, and the
same file roll-over rule (a new file when the current file's size on disk plus the episode's
estimated size reaches ``info.json``'s ``data_files_size_in_mb``). The columns are built from
the numpy arrays directly instead of row by row. Numeric features only (the only kind
:func:`bcnav_pipeline.data.episode.check_episode` accepts).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

#: The per-frame columns LeRobot adds, in the order bcnav's episode buffer holds them (which
#: is the order of the episode's statistics in ``stats.json`` and the per-episode table).
BUFFER_DEFAULT_KEYS = ("episode_index", "frame_index", "timestamp", "index", "task_index")


def episode_buffer(
    features: dict[str, dict],
    fps: int,
    episode_index: int,
    first_frame: int,
    frames: dict[str, np.ndarray],
    task_index: int,
) -> dict[str, np.ndarray]:
    """The episode's columns as LeRobot's ``save_episode`` holds them after stacking.

    ``frames`` are :func:`check_episode` output; ``first_frame`` is the dataset-wide index
    of the episode's first frame. Shape-``(1,)`` features become 1-D arrays, as in LeRobot.
    """
    num_frames = len(next(iter(frames.values())))
    frame_index = np.arange(num_frames, dtype=np.int64)
    defaults = {
        "episode_index": np.full((num_frames,), episode_index),
        "frame_index": frame_index,
        # float32 like the stored column, so stats.json matches a recomputation exactly
        "timestamp": (frame_index / fps).astype(np.float32),
        "index": np.arange(first_frame, first_frame + num_frames),
        "task_index": np.full((num_frames,), task_index),
    }
    buffer = {key: defaults[key] for key in BUFFER_DEFAULT_KEYS}
    for key, values in frames.items():
        shape = tuple(features[key]["shape"])
        buffer[key] = values.reshape(num_frames) if shape == (1,) else values
    return buffer


class FrameFiles:
    """Appends episodes to the frame parquet files of the dataset ``meta`` describes.

    ``meta`` is the dataset's ``LeRobotDatasetMetadata`` (its ``root``, ``features``,
    ``data_path``, ``chunks_size`` and ``data_files_size_in_mb`` are read). Call
    :meth:`close` when done, also after an error.
    """

    def __init__(self, meta: Any) -> None:
        from lerobot.datasets.feature_utils import get_hf_features_from_features

        self._meta = meta
        self._hf_features = get_hf_features_from_features(meta.features)
        self._schema: pa.Schema | None = None
        self._writer: pq.ParquetWriter | None = None
        self._path: Path | None = None
        self._chunk_index = 0
        self._file_index = 0
        self._file_start_frame = 0
        self.num_frames = 0

    def append(self, buffer: dict[str, np.ndarray]) -> dict[str, int]:
        """Write one episode's :func:`episode_buffer`; returns its placement columns of the
        per-episode table (``data/chunk_index``, ``data/file_index``, frame range)."""
        from lerobot.datasets.io_utils import get_file_size_in_mb
        from lerobot.datasets.utils import update_chunk_file_indices

        table = self._table(buffer)
        num_frames = table.num_rows
        if self._path is not None:
            size_mb = get_file_size_in_mb(self._path)
            frames_in_file = self.num_frames - self._file_start_frame
            mb_per_frame = size_mb / frames_in_file if frames_in_file > 0 else 0
            if size_mb + mb_per_frame * num_frames >= self._meta.data_files_size_in_mb:
                self._chunk_index, self._file_index = update_chunk_file_indices(
                    self._chunk_index, self._file_index, self._meta.chunks_size
                )
                self.close()
                self._file_start_frame = self.num_frames
        self._path = self._meta.root / self._meta.data_path.format(
            chunk_index=self._chunk_index, file_index=self._file_index
        )
        if self._writer is None:
            self._path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = pq.ParquetWriter(
                self._path, schema=table.schema, compression="snappy", use_dictionary=True
            )
        self._writer.write_table(table)
        placement = {
            "data/chunk_index": self._chunk_index,
            "data/file_index": self._file_index,
            "dataset_from_index": self.num_frames,
            "dataset_to_index": self.num_frames + num_frames,
        }
        self.num_frames += num_frames
        return placement

    def close(self) -> None:
        """Close the open data file (writes its footer)."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def _table(self, buffer: dict[str, np.ndarray]) -> pa.Table:
        if self._schema is None:
            self._schema = _datasets_schema(self._hf_features, buffer)
        columns = [_arrow_column(buffer[field.name], field.type) for field in self._schema]
        return pa.Table.from_arrays(columns, schema=self._schema)


def _datasets_schema(hf_features: Any, buffer: dict[str, np.ndarray]) -> pa.Schema:
    """The arrow schema ``datasets.Dataset.from_dict`` gives LeRobot's episode tables (column
    order, field types, the ``huggingface`` metadata), from a one-frame slice of ``buffer``."""
    import datasets

    one_frame = {key: buffer[key][:1] for key in hf_features}
    return datasets.Dataset.from_dict(one_frame, features=hf_features, split="train").data.schema


def _arrow_column(values: np.ndarray, arrow_type: pa.DataType) -> pa.Array:
    """``values`` (leading axis = rows) as an arrow array of exactly ``arrow_type``: plain
    values, fixed-size lists (``datasets.Sequence``), lists and ``datasets.ArrayND`` extension
    types (lists of lists) built from the numpy buffer without a Python loop."""
    num_rows = len(values)
    if isinstance(arrow_type, pa.ExtensionType):
        storage = _arrow_column(values, arrow_type.storage_type)
        return pa.ExtensionArray.from_storage(arrow_type, storage)
    if pa.types.is_fixed_size_list(arrow_type):
        inner = values.reshape(num_rows * values.shape[1], *values.shape[2:])
        return pa.FixedSizeListArray.from_arrays(_arrow_column(inner, arrow_type.value_type), type=arrow_type)
    if pa.types.is_list(arrow_type):
        width = values.shape[1]
        offsets = pa.array(np.arange(num_rows + 1, dtype=np.int32) * width, pa.int32())
        inner = values.reshape(num_rows * width, *values.shape[2:])
        return pa.ListArray.from_arrays(offsets, _arrow_column(inner, arrow_type.value_type), type=arrow_type)
    return pa.array(np.ascontiguousarray(values).reshape(num_rows), type=arrow_type)
