"""Write many episodes as LeRobot v3.0 files without LeRobot's per-episode overheads.

``LeRobotDataset.save_episode`` costs ~30 ms for a 260-frame, numeric-only episode (2,100
rollout episodes: ~65 s), nearly all of it overhead that does not depend on what is written:

* ``get_task_index`` once per *frame* (a pandas ``.loc`` lookup, ~45 % of the time);
* ``datasets.Dataset.from_dict`` encoding the episode row by row in Python (~30 %);
* ``np.stack`` over the rows of every column, ``info.json`` and ``stats.json`` rewritten after
  every episode, per-episode statistics from 5,000-bin histograms and the running
  ``aggregate_stats`` fold (~25 %).

This writer produces the same dataset: it drives LeRobot's own ``LeRobotDatasetMetadata``
(``save_episode_tasks``, ``save_episode``, ``finalize``), so ``tasks.parquet``, the
per-episode table (buffered rows, file roll-over) and ``info.json`` are LeRobot's code. The
statistics are computed here, bit for bit as LeRobot computes them
(:mod:`bcnav_pipeline.data.fast_stats`: per episode, and the running fold over episodes). The
frame parquet files are written the way ``DatasetWriter._save_episode_data`` writes them: the
same arrow schema (taken from ``datasets.Dataset.from_dict``), one row group per episode,
snappy with dictionaries, and the same file roll-over rule. ``info.json`` and ``stats.json``
are written once at the end instead of after every episode (same final content), and the
per-episode table is flushed every :data:`METADATA_BUFFER_EPISODES` episodes instead of every
10 (``LeRobotDatasetMetadata.create(metadata_buffer_size=...)``: same rows, fewer row groups,
which ``write_dataset`` rewrites into one anyway; LeRobot's size check for starting a new
per-episode file, at 100 MB of episode rows, then sees the file up to that many rows late).

Numeric features only (the only kind :func:`bcnav_pipeline.data.episode.check_episode`
accepts); ``tests/test_data_batched_writer.py`` checks the content hash, ``stats.json``, the
frame files and the per-episode table (incl. its statistics) against LeRobot's
``save_episode``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .fast_stats import fast_episode_stats, fold_episode_stats

#: Episodes per flush of LeRobot's per-episode table (LeRobot's default: 10, ~10 ms a flush).
METADATA_BUFFER_EPISODES = 200

#: The per-frame columns LeRobot adds, in the order its episode buffer holds them (which is
#: the order of the per-episode ``stats/...`` columns).
_BUFFER_DEFAULT_KEYS = ("episode_index", "frame_index", "timestamp", "index", "task_index")


def write_batched(
    root: Path,
    repo_id: str,
    fps: int,
    spec: dict[str, dict],
    episodes: list[tuple[dict[str, np.ndarray], str]],
    robot_type: str,
) -> None:
    """Create the dataset at ``root`` from ``(frames, task)`` pairs, one episode each.

    ``frames`` are :func:`check_episode` output (cast, validated, every key of ``spec``).
    """
    from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata

    meta = LeRobotDatasetMetadata.create(
        repo_id=repo_id,
        fps=fps,
        features=spec,
        robot_type=robot_type,
        root=root,
        use_videos=False,
        metadata_buffer_size=METADATA_BUFFER_EPISODES,
    )
    frame_files = _FrameFiles(meta)
    task_indices: dict[str, int] = {}
    per_episode_stats: list[dict[str, dict[str, np.ndarray]]] = []
    try:
        with _info_and_stats_written_once(meta, per_episode_stats):
            for index, (frames, task) in enumerate(episodes):
                if task not in task_indices:
                    meta.save_episode_tasks([task])  # writes tasks.parquet for a new task
                    task_indices[task] = meta.get_task_index(task)
                buffer = episode_buffer(meta, index, frames, task_indices[task])
                num_frames = len(buffer["index"])
                per_episode_stats.append(fast_episode_stats(buffer, meta.features))
                placement = frame_files.append(buffer, num_frames)
                meta.save_episode(index, num_frames, [task], per_episode_stats[-1], placement)
    finally:
        frame_files.close()
        meta.finalize()


def episode_buffer(
    meta: Any, index: int, frames: dict[str, np.ndarray], task_index: int
) -> dict[str, np.ndarray]:
    """The columns LeRobot's ``save_episode`` holds after stacking, in its key order."""
    num_frames = len(next(iter(frames.values())))
    frame_index = np.arange(num_frames, dtype=np.int64)
    defaults = {
        "episode_index": np.full((num_frames,), index),
        "frame_index": frame_index,
        # float32 like the stored column, so stats.json matches a recomputation exactly
        "timestamp": (frame_index / meta.fps).astype(np.float32),
        "index": np.arange(meta.total_frames, meta.total_frames + num_frames),
        "task_index": np.full((num_frames,), task_index),
    }
    buffer = {key: defaults[key] for key in _BUFFER_DEFAULT_KEYS}
    for key, values in frames.items():
        shape = tuple(meta.features[key]["shape"])
        buffer[key] = values.reshape(num_frames) if shape == (1,) else values
    return buffer


class _FrameFiles:
    """The frame parquet files, written as ``DatasetWriter._save_episode_data`` writes them.

    One ``ParquetWriter`` per data file, one row group per episode; a new file starts when the
    current file's size on disk plus the episode's estimated size (current bytes per frame
    times its frames) reaches ``data_files_size_in_mb``.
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
        self._next_frame = 0

    def append(self, buffer: dict[str, np.ndarray], num_frames: int) -> dict[str, int]:
        """Write one episode; returns its ``data/...`` placement for the episode table."""
        from lerobot.datasets.io_utils import get_file_size_in_mb
        from lerobot.datasets.utils import update_chunk_file_indices

        table = self._table(buffer)
        if self._path is not None:
            size_mb = get_file_size_in_mb(self._path)
            frames_in_file = self._next_frame - self._file_start_frame
            mb_per_frame = size_mb / frames_in_file if frames_in_file > 0 else 0
            if size_mb + mb_per_frame * num_frames >= self._meta.data_files_size_in_mb:
                self._chunk_index, self._file_index = update_chunk_file_indices(
                    self._chunk_index, self._file_index, self._meta.chunks_size
                )
                self.close()
                self._file_start_frame = self._next_frame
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
            "dataset_from_index": self._next_frame,
            "dataset_to_index": self._next_frame + num_frames,
        }
        self._next_frame += num_frames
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


@contextlib.contextmanager
def _info_and_stats_written_once(meta: Any, per_episode_stats: list[dict]) -> Iterator[None]:
    """Let ``meta.save_episode`` skip its per-episode ``info.json``/``stats.json`` rewrites and
    its running ``aggregate_stats`` fold; when the block ends normally, set ``meta.stats`` to
    :func:`fold_episode_stats` of ``per_episode_stats`` (the same fold, bit for bit, for all
    episodes at once) and write both files once.

    ``LeRobotDatasetMetadata.save_episode`` calls ``write_info``, ``write_stats`` and
    ``aggregate_stats`` from its module namespace; only those three names are patched, for the
    block's duration. (The stub fold keeps the running value; nothing reads it meanwhile.)
    """
    from lerobot.datasets import dataset_metadata

    def skip(*_args: Any, **_kwargs: Any) -> None:
        return None

    def keep_running(stats_list: list[dict]) -> dict:
        return stats_list[0]

    real_write_info, real_write_stats = dataset_metadata.write_info, dataset_metadata.write_stats
    with (
        mock.patch.object(dataset_metadata, "write_info", skip),
        mock.patch.object(dataset_metadata, "write_stats", skip),
        mock.patch.object(dataset_metadata, "aggregate_stats", keep_running),
    ):
        yield
    real_write_info(meta.info, meta.root)
    if per_episode_stats:
        meta.stats = fold_episode_stats(per_episode_stats)
        real_write_stats(meta.stats, meta.root)
