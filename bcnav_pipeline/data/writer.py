"""Write episodes as a LeRobot v3.0 dataset through LeRobot's public building blocks.

LeRobot's recorder (``LeRobotDataset.add_frame`` / ``save_episode``) validates every frame in
Python, looks the task up once per frame, encodes each episode row by row through
``datasets`` and rewrites ``info.json`` and ``stats.json`` after every episode: too slow for
thousands of short episodes (one per evaluation trial). :func:`write_dataset` writes the same
dataset from whole episodes instead, with LeRobot's own parts:

* ``LeRobotDatasetMetadata.create`` makes the folder and ``info.json`` (features, paths, file
  sizes); ``save_episode_tasks`` / ``get_task_index`` keep ``meta/tasks.parquet``;
* each episode's statistics are ``compute_episode_stats``'s, bit for bit, computed in one
  vectorised pass (:func:`bcnav_pipeline.data.fast_stats.fast_episode_stats`; LeRobot loops
  over every feature dimension, the larger part of a write of bcnav's 72-beam features), and a
  one-frame episode's 2-D features are reduced like a longer episode's
  (:func:`bcnav_pipeline.data.stats.episode_stats`); ``aggregate_stats`` folds them episode by
  episode, as the recorder does; ``write_info`` and ``write_stats`` write both files once;
* :mod:`bcnav_pipeline.data.frame_files` writes the frame parquet files and
  :mod:`bcnav_pipeline.data.episode_table` the per-episode table the way the recorder lays
  them out, plus bcnav's ``bcnav/*`` episode-metadata columns.

Nothing of LeRobot is patched. Because the file layout is LeRobot's, not an API, the writer
refuses a ``lerobot`` version it was not tested with (:data:`TESTED_LEROBOT_VERSIONS`);
``tests/test_data_writer_oracle.py`` checks that ``LeRobotDataset`` reads back the same frames
and statistics as from LeRobot's own recorder.

Example::

    summary = write_dataset(tmp / "planner_raw", "bcnav/simple_planner_raw", 10,
                            raw_features(), episodes)
"""

from __future__ import annotations

import json
import logging
import shutil
import time
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass, field
from importlib import metadata as package_metadata
from pathlib import Path
from typing import Any

import numpy as np

from .episode import LEROBOT_DEFAULT_KEYS, Episode, check_episode, task_string
from .episode_table import EpisodeTable
from .fast_stats import fast_episode_stats
from .features import FeatureSpec, normalize_spec
from .frame_files import FrameFiles, episode_buffer
from .layout import PROVENANCE_FILE

logger = logging.getLogger(__name__)

#: ``lerobot`` releases this writer was tested with (``tests/test_data_writer_oracle.py``).
TESTED_LEROBOT_VERSIONS = ("0.6.1",)


class UntestedLeRobotError(RuntimeError):
    """The installed ``lerobot`` is not a release the dataset writer was tested with."""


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


def check_lerobot_version(installed: str | None = None) -> None:
    """Raise :class:`UntestedLeRobotError` unless ``installed`` (default: the installed
    ``lerobot``) is one of :data:`TESTED_LEROBOT_VERSIONS`."""
    if installed is None:
        try:
            installed = package_metadata.version("lerobot")
        except package_metadata.PackageNotFoundError:
            installed = "none"
    if installed not in TESTED_LEROBOT_VERSIONS:
        tested = ", ".join(TESTED_LEROBOT_VERSIONS)
        raise UntestedLeRobotError(
            f"bcnav's dataset writer lays out LeRobot's files itself and was tested with lerobot "
            f"{tested}, but lerobot {installed} is installed: install "
            f"lerobot[dataset]=={TESTED_LEROBOT_VERSIONS[-1]}, "
            f"or run tests/test_data_writer_oracle.py with {installed} and add it to "
            f"TESTED_LEROBOT_VERSIONS in bcnav_pipeline/data/writer.py"
        )


def write_dataset(
    root: Path,
    repo_id: str,
    fps: int,
    features: FeatureSpec,
    episodes: Iterable[Episode],
    provenance: dict[str, Any] | None = None,
    robot_type: str = "husky",
) -> DatasetSummary:
    """Write ``episodes`` to a new LeRobot dataset at ``root``.

    Every episode is checked first (:func:`check_episode`): a bad one raises ``ValueError``
    naming the episode, the key and the problem before anything is written. ``root`` must
    not exist or be an empty folder. On failure during writing, ``root`` is removed again.
    An untested ``lerobot`` release raises :class:`UntestedLeRobotError` before anything is
    written.

    Args:
        root: dataset folder to create (a stage passes ``ctx.output_path(...)``).
        repo_id: LeRobot repo id, e.g. ``"bcnav/simple_planner_raw"``.
        fps: frame rate [Hz]; timestamps are ``frame_index / fps``.
        features: feature spec (:func:`raw_features`, :func:`decision_features`, ...).
        episodes: the episodes, in order; episode ``k`` gets ``episode_index`` ``k``.
        provenance: JSON-able facts about how the data was made (stage, params, git SHA),
            stored in ``meta/bcnav.json`` and shown on the dataset card.
        robot_type: LeRobot ``robot_type`` of ``info.json``.
    """
    check_lerobot_version()
    root = Path(root)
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
        _write(root, repo_id, fps, spec, prepared, robot_type)
        summary = DatasetSummary(
            root=root,
            repo_id=repo_id,
            fps=fps,
            num_episodes=len(prepared),
            num_frames=sum(ep.num_frames for _, ep in prepared),
            sources=dict(sorted(Counter(ep.metadata.source for _, ep in prepared).items())),
            write_seconds=time.perf_counter() - started,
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
) -> None:
    """The dataset files: frames, per-episode table, tasks, ``info.json``, ``stats.json``."""
    from lerobot.datasets.compute_stats import aggregate_stats
    from lerobot.datasets.dataset_metadata import LeRobotDatasetMetadata
    from lerobot.datasets.io_utils import write_info, write_stats

    meta = LeRobotDatasetMetadata.create(
        repo_id=repo_id, fps=fps, features=spec, robot_type=robot_type, root=root, use_videos=False
    )
    frame_files = FrameFiles(meta)
    table = EpisodeTable(meta)
    task_indices: dict[str, int] = {}
    stats: dict[str, dict[str, np.ndarray]] | None = None
    try:
        for index, (frames, episode) in enumerate(prepared):
            task = episode.task or task_string(episode.metadata)
            if task not in task_indices:
                meta.save_episode_tasks([task])  # writes tasks.parquet for a new task
                task_indices[task] = meta.get_task_index(task)
            first_frame = frame_files.num_frames
            buffer = episode_buffer(meta.features, fps, index, first_frame, frames, task_indices[task])
            one_episode = fast_episode_stats(buffer, meta.features)
            table.add(index, [task], frame_files.append(buffer), one_episode, episode.metadata)
            # the recorder's running fold, one episode at a time (same rounding)
            stats = one_episode if stats is None else aggregate_stats([stats, one_episode])
    finally:
        frame_files.close()
    table.write()
    meta.info.total_episodes = len(prepared)
    meta.info.total_frames = frame_files.num_frames
    meta.info.total_tasks = len(meta.tasks)
    meta.info.splits = {"train": f"0:{len(prepared)}"}
    write_info(meta.info, root)
    # aggregate_stats orders keys by a set; keep the episode's order so stats.json is stable
    write_stats({key: stats[key] for key in one_episode}, root)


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
        root.rmdir()  # LeRobotDatasetMetadata.create insists on creating the folder itself
    root.parent.mkdir(parents=True, exist_ok=True)


def _check_fps(fps: Any) -> int:
    if isinstance(fps, bool) or float(fps) != int(float(fps)) or int(float(fps)) < 1:
        raise ValueError(f"fps must be a positive integer (LeRobot stores an int), got {fps!r}")
    return int(float(fps))
