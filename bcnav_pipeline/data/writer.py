"""Write episodes as a LeRobot v3.0 dataset with the real ``lerobot`` library.

Two writers produce the same dataset (same content hash, same ``stats.json``):

* ``"batched"`` (default): :func:`bcnav_pipeline.data.batched_writer.write_batched` drives
  LeRobot's ``LeRobotDatasetMetadata`` itself and writes the frame files the way LeRobot's
  ``DatasetWriter`` does, without LeRobot's per-episode overheads (~10x faster for thousands
  of short episodes, e.g. one per evaluation trial: ``python -m bcnav_pipeline.benchmarks.data``).
* ``"lerobot"``: every episode is handed to ``LeRobotDataset.save_episode(episode_data=...)``
  as a complete, pre-validated episode buffer (what ``add_frame`` would have accumulated), so
  the per-frame Python loop and its per-frame validation are skipped; LeRobot writes the
  parquet files, the per-episode table, ``tasks.parquet``, ``info.json`` and ``stats.json``.
  It is the reference the batched writer is tested against.

Example::

    summary = write_dataset(tmp / "planner_raw", "bcnav/simple_planner_raw", 10,
                            raw_features(), episodes)
"""

from __future__ import annotations

import contextlib
import json
import logging
import shutil
import time
from collections import Counter
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .batched_writer import write_batched
from .episode import LEROBOT_DEFAULT_KEYS, Episode, check_episode, task_string
from .features import FeatureSpec, normalize_spec
from .layout import (
    COL_EXTRA,
    COL_GOAL,
    COL_SEED,
    COL_SOURCE,
    COL_START,
    COL_TASK_ID,
    COL_WORLD,
    PROVENANCE_FILE,
    episode_files,
)
from .stats import episode_stats

logger = logging.getLogger(__name__)

#: Accepted ``writer=`` values of :func:`write_dataset`.
WRITERS = ("batched", "lerobot")


@dataclass(frozen=True)
class DatasetSummary:
    """What :func:`write_dataset` wrote."""

    root: Path
    repo_id: str
    fps: int
    num_episodes: int
    num_frames: int
    sources: dict[str, int] = field(default_factory=dict)
    write_seconds: float = 0.0

    @property
    def frames_per_second(self) -> float:
        """Write throughput [frames/s]."""
        return self.num_frames / self.write_seconds if self.write_seconds > 0 else float("inf")


def write_dataset(
    root: Path,
    repo_id: str,
    fps: int,
    features: FeatureSpec,
    episodes: Iterable[Episode],
    provenance: dict[str, Any] | None = None,
    robot_type: str = "husky",
    *,
    writer: str = "batched",
    fast_path: bool = True,
) -> DatasetSummary:
    """Write ``episodes`` to a new LeRobot dataset at ``root``.

    Every episode is checked first (:func:`check_episode`): a bad one raises ``ValueError``
    naming the episode, the key and the problem before anything is written. ``root`` must
    not exist or be an empty folder. On failure during writing, ``root`` is removed again.

    Args:
        root: dataset folder to create (a stage passes ``ctx.output_path(...)``).
        repo_id: LeRobot repo id, e.g. ``"bcnav/simple_planner_raw"``.
        fps: frame rate [Hz]; timestamps are ``frame_index / fps``.
        features: feature spec (:func:`raw_features`, :func:`decision_features`, ...).
        episodes: the episodes, in order; episode ``k`` gets ``episode_index`` ``k``.
        provenance: JSON-able facts about how the data was made (stage, params, git SHA),
            stored in ``meta/bcnav.json`` and shown on the dataset card.
        robot_type: LeRobot ``robot_type`` of ``info.json``.
        writer: ``"batched"`` or ``"lerobot"`` (see the module docstring; same dataset).
        fast_path: with ``False``, LeRobot's own ``save_episode`` for every episode with
            nothing skipped (the slowest, plainest path; ``writer`` is then ignored); with
            ``True``, the ``"lerobot"`` writer skips two LeRobot steps that are no-ops on
            numeric-only data (same files).
    """
    root = Path(root)
    if writer not in WRITERS:
        raise ValueError(f"writer must be one of {list(WRITERS)}, got {writer!r}")
    fps = _check_fps(fps)
    spec = normalize_spec(features)
    for key in spec:
        if key in LEROBOT_DEFAULT_KEYS:
            raise ValueError(f"feature {key!r} is added by LeRobot itself; remove it from the spec")
    episode_list = list(episodes)
    if not episode_list:
        raise ValueError(f"{root}: no episodes to write (LeRobot cannot load an empty dataset)")
    prepared = [(check_episode(ep, spec, f"episode {i}"), ep) for i, ep in enumerate(episode_list)]
    provenance = dict(provenance or {})
    try:
        json.dumps(provenance, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"provenance is not JSON-able: {exc}") from None
    _prepare_root(root)
    import lerobot.datasets  # noqa: F401  (heavy import kept out of the timing)

    started = time.perf_counter()
    try:
        if writer == "batched" and fast_path:
            with_tasks = [(frames, ep.task or task_string(ep.metadata)) for frames, ep in prepared]
            write_batched(root, repo_id, fps, spec, with_tasks, robot_type)
        else:
            _write(root, repo_id, fps, spec, prepared, robot_type, fast_path)
        _write_episode_metadata(root, [ep for _, ep in prepared])
        elapsed = time.perf_counter() - started
        summary = DatasetSummary(
            root=root,
            repo_id=repo_id,
            fps=fps,
            num_episodes=len(prepared),
            num_frames=sum(ep.num_frames for _, ep in prepared),
            sources=dict(sorted(Counter(ep.metadata.source for _, ep in prepared).items())),
            write_seconds=elapsed,
        )
        _write_provenance(root, summary, provenance)
    except BaseException:
        shutil.rmtree(root, ignore_errors=True)
        raise
    logger.info(
        "wrote %s: %d episodes, %d frames in %.2f s (%.0f frames/s)",
        root,
        summary.num_episodes,
        summary.num_frames,
        summary.write_seconds,
        summary.frames_per_second,
    )
    return summary


def _write(
    root: Path,
    repo_id: str,
    fps: int,
    spec: FeatureSpec,
    prepared: list[tuple[dict[str, np.ndarray], Episode]],
    robot_type: str,
    fast_path: bool,
) -> None:
    from lerobot.datasets import LeRobotDataset

    dataset = LeRobotDataset.create(
        repo_id=repo_id,
        fps=fps,
        features=spec,
        root=root,
        robot_type=robot_type,
        use_videos=False,
        video_backend="pyav",  # no videos; skips probing torchcodec
    )
    skip = _skip_image_embedding(spec) if fast_path else contextlib.nullcontext()
    with skip, _one_frame_safe_stats():
        _save_all(dataset, fps, prepared)


@contextlib.contextmanager
def _one_frame_safe_stats() -> Iterator[None]:
    """Make LeRobot's writer compute per-episode stats with :func:`episode_stats`.

    LeRobot 0.6.1 gives a one-frame episode's 2-D features (``observation.lidar_stack``,
    (2, 72)) stats of shape (2, 72) instead of the (72,) of every longer episode, and saving
    such an episode next to others fails with ``ArrowInvalid``. ``episode_stats`` is LeRobot's
    ``compute_episode_stats`` with that one case reduced like the others, so ``stats.json`` and
    the per-episode stats columns keep LeRobot's multi-frame shapes.
    """
    from lerobot.datasets import dataset_writer

    with mock.patch.object(dataset_writer, "compute_episode_stats", episode_stats):
        yield


def _save_all(dataset: Any, fps: int, prepared: list[tuple[dict[str, np.ndarray], Episode]]) -> None:
    try:
        for index, (frames, episode) in enumerate(prepared):
            num_frames = episode.num_frames
            frame_index = np.arange(num_frames, dtype=np.int64)
            buffer: dict[str, Any] = {
                "size": num_frames,
                "task": [episode.task or task_string(episode.metadata)] * num_frames,
                "episode_index": index,
                "frame_index": frame_index,
                # float32 like the stored column, so stats.json matches a recomputation exactly
                "timestamp": (frame_index / fps).astype(np.float32),
                "index": frame_index,  # replaced by LeRobot with the global index
                "task_index": frame_index,  # replaced by LeRobot from the task strings
                **frames,
            }
            dataset.save_episode(episode_data=buffer)
    finally:
        dataset.finalize()


@contextlib.contextmanager
def _skip_image_embedding(spec: FeatureSpec) -> Iterator[None]:
    """Skip two per-episode costs of LeRobot's writer that do nothing for numeric-only data.

    * ``embed_images``: ``DatasetWriter._save_episode_data`` runs
      ``datasets.Dataset.map(embed_table_storage)`` one row at a time on every episode; without
      image or video keys it changes nothing but costs ~2 ms per frame (85 % of the write time).
    * ``generate_fingerprint``: ``datasets.Dataset.from_dict`` pickles the whole episode to
      fingerprint a temporary table that is never cached or transformed; a random fingerprint
      (``datasets``' own fallback) replaces it.

    The written files are the same either way (``tests/test_data_writer.py`` compares the
    content hash and ``stats.json`` with ``fast_path=False``).
    """
    if any(ft["dtype"] in ("image", "video") for ft in spec.values()):
        yield
        return
    from lerobot.datasets import dataset_writer

    from datasets import arrow_dataset, fingerprint

    with (
        mock.patch.object(dataset_writer, "embed_images", lambda dataset: dataset),
        mock.patch.object(
            arrow_dataset, "generate_fingerprint", lambda dataset: fingerprint.generate_random_fingerprint()
        ),
    ):
        yield


def _write_episode_metadata(root: Path, episodes: list[Episode]) -> None:
    """Add the ``bcnav/`` metadata columns to LeRobot's per-episode parquet table."""
    for path in episode_files(root):
        table = pq.read_table(path)
        indices = table.column("episode_index").to_pylist()
        metas = [episodes[i].metadata for i in indices]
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
        tmp = path.with_suffix(".parquet.tmp")
        pq.write_table(table, tmp, compression="snappy")
        tmp.replace(path)


def _write_provenance(root: Path, summary: DatasetSummary, provenance: dict[str, Any]) -> None:
    import lerobot

    from bcnav_pipeline import __version__

    record = {
        "repo_id": summary.repo_id,
        "fps": summary.fps,
        "num_episodes": summary.num_episodes,
        "num_frames": summary.num_frames,
        "sources": summary.sources,
        "bcnav_version": __version__,
        "lerobot_version": getattr(lerobot, "__version__", "unknown"),
        "provenance": provenance,
    }
    path = root / PROVENANCE_FILE
    path.write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")


def _prepare_root(root: Path) -> None:
    if root.exists():
        if not root.is_dir() or any(root.iterdir()):
            raise ValueError(f"{root}: output folder exists and is not empty")
        root.rmdir()  # LeRobotDataset.create insists on creating the folder itself
    root.parent.mkdir(parents=True, exist_ok=True)


def _check_fps(fps: Any) -> int:
    if isinstance(fps, bool) or float(fps) != int(float(fps)) or int(float(fps)) < 1:
        raise ValueError(f"fps must be a positive integer (LeRobot stores an int), got {fps!r}")
    return int(float(fps))
