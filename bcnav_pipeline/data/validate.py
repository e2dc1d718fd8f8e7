"""Check a dataset folder: schema, indices, timestamps, statistics, metadata, LeRobot loading.

:func:`validate_dataset` returns every problem it finds (an empty list means valid), so a
caller can report them all at once (``bcnav dataset validate`` exits 2 listing them).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from .episode import LEROBOT_DEFAULT_KEYS
from .features import normalize_spec
from .layout import TASKS_FILE, data_files, episode_files
from .reader import (
    PARQUET_READ_ERRORS,
    column_to_numpy,
    load_lerobot,
    read_episode_records,
    read_frame_table,
    read_info,
    unreadable_parquet,
)
from .stats import check_stats

logger = logging.getLogger(__name__)

CODEBASE_VERSION = "v3.0"
TIMESTAMP_TOLERANCE_S = 1e-4  # LeRobotDataset's default tolerance_s


def validate_dataset(root: Path, load_check: bool = True) -> list[str]:
    """Every reason the dataset at ``root`` is not a valid bcnav/LeRobot dataset.

    Checks: ``info.json`` schema and version; data columns, shapes, dtypes and finite
    values against the features; totals; contiguous ``episode_index``, ``index`` and
    per-episode ``frame_index``; timestamps equal to ``frame_index / fps`` (within
    1e-4 s); task indices; ``stats.json`` against recomputed statistics; bcnav episode
    metadata on every episode; and (``load_check``) that ``LeRobotDataset`` loads it.
    """
    root = Path(root)
    try:
        info = read_info(root)
    except ValueError as exc:
        return [str(exc)]
    problems: list[str] = []
    features = _check_info(info, problems)
    if features is None:
        return problems
    if not data_files(root):
        problems.append("data/: no parquet files")
    if not episode_files(root):
        problems.append("meta/episodes/: no parquet files")
    if problems:
        return problems

    arrays = _check_columns(root, features, problems)
    try:
        records = read_episode_records(root)
    except ValueError as exc:
        return [*problems, str(exc)]
    _check_totals(info, arrays, records, problems)
    if arrays is not None:
        _check_indices(arrays, records, int(info["fps"]), problems)
        _check_tasks(root, arrays, problems)
    for record in records:
        if record.problem:
            problems.append(record.problem)
    if arrays is not None:
        try:
            problems.extend(check_stats(root))
        except Exception as exc:  # noqa: BLE001 - a broken dataset may break the recomputation
            problems.append(f"stats: cannot recompute: {type(exc).__name__}: {exc}")
    if load_check:
        try:
            dataset = load_lerobot(root)
            if len(dataset) != int(info["total_frames"]):
                problems.append(
                    f"LeRobotDataset sees {len(dataset)} frames, info.json says {info['total_frames']}"
                )
        except Exception as exc:  # noqa: BLE001 - any loading failure is a reason to report
            problems.append(f"LeRobotDataset does not load it: {type(exc).__name__}: {exc}")
    return problems


def _check_info(info: dict, problems: list[str]) -> dict | None:
    version = info.get("codebase_version")
    if version != CODEBASE_VERSION:
        problems.append(f"info.json: codebase_version is {version!r}, expected {CODEBASE_VERSION!r}")
    fps = info.get("fps")
    if not isinstance(fps, int) or fps < 1:
        problems.append(f"info.json: fps must be a positive integer, got {fps!r}")
    raw = info.get("features")
    if not isinstance(raw, dict) or not raw:
        problems.append("info.json: no features")
        return None
    for key, ft in raw.items():
        if not isinstance(ft, dict) or "dtype" not in ft or "shape" not in ft:
            problems.append(f"info.json: feature {key!r} lacks dtype or shape")
    missing = [k for k in LEROBOT_DEFAULT_KEYS if k not in raw]
    if missing:
        problems.append(f"info.json: LeRobot default features missing {missing}")
    for key in ("total_episodes", "total_frames"):
        if not isinstance(info.get(key), int):
            problems.append(f"info.json: {key} missing or not an integer")
    if problems:
        return None
    return normalize_spec(raw)


def _check_columns(root: Path, features: dict, problems: list[str]) -> dict[str, np.ndarray] | None:
    columns: set[str] = set()
    unreadable = False
    for path in data_files(root):
        rel = path.relative_to(root)
        try:
            names = set(pq.read_schema(path).names)
        except PARQUET_READ_ERRORS as exc:
            problems.append(unreadable_parquet(rel, exc))
            unreadable = True
            continue
        for key in sorted(set(features) - names):
            problems.append(f"{rel}: column {key!r} of the features is missing")
        for key in sorted(names - set(features)):
            problems.append(f"{rel}: column {key!r} is not in the features")
        columns |= names
    if unreadable:
        return None
    wanted = [k for k in features if k in columns]
    try:
        table = read_frame_table(root, columns=wanted if "index" in wanted else None)
    except Exception as exc:  # noqa: BLE001
        problems.append(f"data/: cannot read the frames: {exc}")
        return None
    arrays: dict[str, np.ndarray] = {}
    for key in wanted:
        ft = features[key]
        try:
            values = column_to_numpy(table.column(key), ft["shape"])
        except (ValueError, TypeError) as exc:
            problems.append(f"data/: column {key!r} does not have shape {ft['shape']}: {exc}")
            continue
        if ft["dtype"] in ("float32", "float64") and not np.isfinite(values).all():
            bad = int(np.flatnonzero(~np.isfinite(values.reshape(len(values), -1)).all(axis=1))[0])
            problems.append(f"data/: column {key!r} has NaN or infinite values (first at row {bad})")
        arrays[key] = values.reshape(len(values)) if tuple(ft["shape"]) == (1,) else values
    return arrays if all(k in arrays for k in LEROBOT_DEFAULT_KEYS) else None


def _check_totals(info: dict, arrays: dict | None, records: list, problems: list[str]) -> None:
    if len(records) != info["total_episodes"]:
        problems.append(
            f"info.json: total_episodes is {info['total_episodes']}, the episode table has {len(records)}"
        )
    if arrays is not None and len(arrays["index"]) != info["total_frames"]:
        problems.append(
            f"info.json: total_frames is {info['total_frames']}, the data has {len(arrays['index'])} rows"
        )


def _check_indices(arrays: dict[str, np.ndarray], records: list, fps: int, problems: list[str]) -> None:
    index = arrays["index"]
    if not np.array_equal(index, np.arange(len(index))):
        problems.append("data/: 'index' is not contiguous 0..N-1")
    episode_indices = [r.episode_index for r in records]
    if episode_indices != list(range(len(records))):
        problems.append(f"meta/episodes: episode_index is not contiguous 0..{len(records) - 1}")
    expected_from = 0
    for record in records:
        where = f"episode {record.episode_index}"
        if record.dataset_from_index != expected_from:
            problems.append(f"{where}: starts at frame {record.dataset_from_index}, expected {expected_from}")
        if record.dataset_to_index - record.dataset_from_index != record.length:
            problems.append(f"{where}: length {record.length} does not match its frame range")
        expected_from = record.dataset_to_index
        rows = slice(record.dataset_from_index, record.dataset_to_index)
        if not np.all(arrays["episode_index"][rows] == record.episode_index):
            problems.append(f"{where}: rows {rows.start}..{rows.stop - 1} carry other episode indices")
        frame_index = arrays["frame_index"][rows]
        if not np.array_equal(frame_index, np.arange(len(frame_index))):
            problems.append(f"{where}: frame_index is not contiguous 0..{len(frame_index) - 1}")
            continue
        error_s = np.abs(arrays["timestamp"][rows].astype(np.float64) - frame_index / fps)
        if len(error_s) and float(error_s.max()) > TIMESTAMP_TOLERANCE_S:
            worst = int(np.argmax(error_s))
            problems.append(
                f"{where}: timestamp at frame {worst} is off frame_index/fps by {error_s[worst]:.3g} s"
            )
    if expected_from != len(index):
        problems.append(f"meta/episodes: episodes cover {expected_from} frames, the data has {len(index)}")


def _check_tasks(root: Path, arrays: dict[str, np.ndarray], problems: list[str]) -> None:
    path = root / TASKS_FILE
    if not path.is_file():
        problems.append(f"{TASKS_FILE}: missing")
        return
    try:
        num_tasks = pq.read_metadata(path).num_rows
    except PARQUET_READ_ERRORS as exc:
        problems.append(unreadable_parquet(TASKS_FILE, exc))
        return
    task_index = arrays["task_index"]
    if len(task_index) and (task_index.min() < 0 or task_index.max() >= num_tasks):
        problems.append(f"data/: task_index outside 0..{num_tasks - 1} of {TASKS_FILE}")
