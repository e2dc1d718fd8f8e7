"""Read bcnav datasets back: episodes as numpy arrays plus metadata, or as a ``LeRobotDataset``.

:func:`read_episodes` reads the parquet files directly with pyarrow (fast, no torch); the same
folder also loads with :func:`load_lerobot` (``LeRobotDataset(repo_id, root=root)``, offline).
"""

from __future__ import annotations

import json
import logging
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .episode import LEROBOT_DEFAULT_KEYS, Episode, EpisodeMetadata
from .features import FeatureSpec, normalize_spec
from .layout import (
    COL_EXTRA,
    COL_GOAL,
    COL_SEED,
    COL_SOURCE,
    COL_START,
    COL_TASK_ID,
    COL_WORLD,
    INFO_FILE,
    PROVENANCE_FILE,
    data_files,
    episode_files,
    is_dataset_dir,
)

if TYPE_CHECKING:
    from lerobot.datasets import LeRobotDataset

logger = logging.getLogger(__name__)

METADATA_COLUMNS = (COL_WORLD, COL_TASK_ID, COL_START, COL_GOAL, COL_SEED, COL_SOURCE, COL_EXTRA)


@dataclass(frozen=True)
class EpisodeRecord:
    """One row of the per-episode table: index, frame range, task text and metadata."""

    episode_index: int
    length: int
    dataset_from_index: int
    dataset_to_index: int
    tasks: tuple[str, ...]
    metadata: EpisodeMetadata | None
    problem: str | None = None


def read_info(root: Path) -> dict[str, Any]:
    """``meta/info.json`` as a dict; ``ValueError`` if the folder is not a dataset."""
    root = Path(root)
    if not is_dataset_dir(root):
        raise ValueError(f"{root}: not a LeRobot dataset (no {INFO_FILE})")
    try:
        return json.loads((root / INFO_FILE).read_text())
    except json.JSONDecodeError as exc:
        raise ValueError(f"{root / INFO_FILE}: not valid JSON: {exc}") from None


def read_features(root: Path, include_defaults: bool = False) -> FeatureSpec:
    """The feature spec of the dataset at ``root`` (tuple shapes)."""
    features = normalize_spec(read_info(root)["features"])
    if include_defaults:
        return features
    return {k: v for k, v in features.items() if k not in LEROBOT_DEFAULT_KEYS}


def read_provenance(root: Path) -> dict[str, Any]:
    """``meta/bcnav.json`` (how the data was made), or ``{}`` when absent."""
    path = Path(root) / PROVENANCE_FILE
    if not path.is_file():
        return {}
    return json.loads(path.read_text())


#: What pyarrow raises for a corrupt or truncated Parquet file.
PARQUET_READ_ERRORS = (pa.ArrowException, OSError)


def unreadable_parquet(where: Path | str, exc: Exception) -> str:
    """The problem text for a Parquet file pyarrow cannot read."""
    return f"{where}: not a readable Parquet file: {exc}"


def read_parquet(path: Path, columns: list[str] | None = None) -> pa.Table:
    """One Parquet file as a table; a corrupt or truncated file is a ValueError naming it."""
    try:
        return pq.read_table(path, columns=columns)
    except PARQUET_READ_ERRORS as exc:
        raise ValueError(unreadable_parquet(path, exc)) from None


def read_episode_records(root: Path) -> list[EpisodeRecord]:
    """The per-episode table in episode order, with bcnav metadata parsed (no frame data).

    A row whose metadata is missing or invalid gets ``metadata=None`` and a ``problem`` text.
    """
    root = Path(root)
    files = episode_files(root)
    if not files:
        return []
    table = pa.concat_tables([read_parquet(p) for p in files], promote_options="default")
    rows = table.to_pylist()
    records = []
    for row in sorted(rows, key=lambda r: int(r["episode_index"])):
        index = int(row["episode_index"])
        metadata, problem = _parse_metadata(row, f"episode {index}")
        records.append(
            EpisodeRecord(
                episode_index=index,
                length=int(row["length"]),
                dataset_from_index=int(row["dataset_from_index"]),
                dataset_to_index=int(row["dataset_to_index"]),
                tasks=tuple(row.get("tasks") or ()),
                metadata=metadata,
                problem=problem,
            )
        )
    return records


def read_frame_table(root: Path, columns: list[str] | None = None) -> pa.Table:
    """All frames as one pyarrow table, sorted by global ``index``."""
    root = Path(root)
    files = data_files(root)
    if not files:
        raise ValueError(f"{root}: dataset has no data files under data/")
    table = pa.concat_tables([read_parquet(p, columns) for p in files])
    if columns is None or "index" in columns:
        order = np.argsort(table.column("index").to_numpy(), kind="stable")
        if not np.array_equal(order, np.arange(len(order))):
            table = table.take(pa.array(order))
    return table


def column_to_numpy(column: pa.ChunkedArray | pa.Array, shape: tuple[int, ...]) -> np.ndarray:
    """A (fixed-size) list column as an array of shape ``(N, *shape)``; ``(1,)`` stays ``(N, 1)``."""
    array = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    if isinstance(array.type, pa.ExtensionType):
        array = array.storage
    num_rows = len(array)
    while (
        pa.types.is_list(array.type)
        or pa.types.is_fixed_size_list(array.type)
        or pa.types.is_large_list(array.type)
    ):
        array = array.flatten()
    values = array.to_numpy(zero_copy_only=False)
    return values.reshape((num_rows, *shape))


def read_episodes(
    root: Path,
    episodes: list[int] | None = None,
    keys: list[str] | None = None,
) -> list[Episode]:
    """Every episode (or those in ``episodes``) with its frames and metadata.

    Frames hold the dataset's own feature keys (or ``keys``) in their feature dtype and shape;
    LeRobot's bookkeeping columns are left out, so the result can be written again with
    :func:`write_dataset`. Raises ``ValueError`` if an episode has no bcnav metadata.
    """
    root = Path(root)
    features = read_features(root)
    wanted = list(features) if keys is None else list(keys)
    unknown = [k for k in wanted if k not in features]
    if unknown:
        raise ValueError(f"{root}: unknown feature keys {unknown}; has {list(features)}")
    records = read_episode_records(root)
    if episodes is not None:
        by_index = {r.episode_index: r for r in records}
        missing = [i for i in episodes if i not in by_index]
        if missing:
            raise ValueError(f"{root}: no episodes {missing}")
        records = [by_index[i] for i in episodes]
    table = read_frame_table(root, columns=["index", *wanted])
    index = table.column("index").to_numpy()
    arrays = {k: column_to_numpy(table.column(k), features[k]["shape"]) for k in wanted}
    out: list[Episode] = []
    for record in records:
        if record.metadata is None:
            raise ValueError(f"{root}: {record.problem}")
        lo = int(np.searchsorted(index, record.dataset_from_index))
        hi = int(np.searchsorted(index, record.dataset_to_index))
        frames = {k: arrays[k][lo:hi].astype(features[k]["dtype"], copy=False) for k in wanted}
        task = record.tasks[0] if record.tasks else None
        out.append(Episode(frames=frames, metadata=record.metadata, task=task))
    return out


def load_lerobot(root: Path, repo_id: str | None = None, **kwargs: Any) -> LeRobotDataset:
    """``LeRobotDataset(repo_id, root=root)`` from local files only (never downloads).

    ``repo_id`` defaults to the one recorded in ``meta/bcnav.json`` (or ``local/<folder>``).
    Extra keyword arguments go to ``LeRobotDataset`` (e.g. ``episodes=``, ``episode_filter=``).
    """
    root = Path(root)
    read_info(root)
    if not data_files(root) or not episode_files(root):
        raise ValueError(f"{root}: dataset is incomplete (no data or episode files)")
    from lerobot.datasets import LeRobotDataset

    if repo_id is None:
        repo_id = read_provenance(root).get("repo_id") or f"local/{root.name}"
    kwargs.setdefault("video_backend", "pyav")  # numeric data only; skips probing torchcodec
    return LeRobotDataset(repo_id, root=root, **kwargs)


def _parse_metadata(row: dict[str, Any], where: str) -> tuple[EpisodeMetadata | None, str | None]:
    missing = [c for c in METADATA_COLUMNS if c not in row]
    if missing:
        return None, f"{where}: episode metadata columns missing {missing}"
    try:
        extra = json.loads(row[COL_EXTRA]) if row[COL_EXTRA] else {}
        data = {
            "world": row[COL_WORLD],
            "task_id": row[COL_TASK_ID],
            "start": row[COL_START],
            "goal": row[COL_GOAL],
            "seed": row[COL_SEED],
            "source": row[COL_SOURCE],
            "extra": extra,
        }
        return EpisodeMetadata.from_dict(data, where), None
    except (ValueError, TypeError) as exc:
        return None, str(exc) if str(exc).startswith(where) else f"{where}: {exc}"
