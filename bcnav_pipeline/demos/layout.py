"""Where real recordings lie, and reading one whatever its format.

Folder layout of ``<ingest.raw_dir>/<suite>/`` (default ``datasets/raw/<suite>/``)::

    <world>/<task_id>/<name>.csv        pose log (t, x, y, yaw[, v, omega]), source "csv"
    <world>/<task_id>/<name>.parquet    the same as Parquet, source "csv"
    <world>/<task_id>/<name>.bag        ROS 1 bag, source "rosbag"
    <world>/<task_id>/<name>/           ROS 2 bag folder (metadata.yaml + .db3/.mcap), "rosbag"
    <world>/<task_id>/<name>.teleop.parquet   a `bcnav demos teleop` recording, source "teleop"

``<world>`` is a world name (``bcnav world list``) and ``<task_id>`` one of its tasks. The task's
kind in the world file decides where a recording goes: ``human`` tasks of the suite's train
world are fine-tuning demonstrations (``human_raw``); ``eval`` tasks of either world of the
suite are held-out reference demonstrations (``human_eval_raw``). Files starting with ``.`` or
``_`` and ``README*`` files are ignored; anything else is an error.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from bcnav_pipeline.demos.pose_log import POSE_LOG_SUFFIXES, read_pose_log
from bcnav_pipeline.demos.recording import Recording, RecordingError
from bcnav_pipeline.demos.rosbag_log import is_rosbag, read_rosbag

TELEOP_SUFFIX = ".teleop.parquet"


@dataclass(frozen=True)
class RecordingFile:
    """One recording found under a suite's raw folder."""

    path: Path
    world: str
    task_id: str
    fmt: str  # "pose_log", "teleop" or "rosbag"


def _ignored(path: Path) -> bool:
    return path.name.startswith((".", "_")) or path.name.upper().startswith("README")


def recording_format(path: Path) -> str | None:
    """"pose_log", "teleop", "rosbag", or None when ``path`` is no recording."""
    if path.name.endswith(TELEOP_SUFFIX):
        return "teleop"
    if path.is_file() and path.suffix in POSE_LOG_SUFFIXES:
        return "pose_log"
    if is_rosbag(path):
        return "rosbag"
    return None


def discover_recordings(suite_dir: Path) -> list[RecordingFile]:
    """Every recording under ``suite_dir`` (layout above), sorted by path.

    Raises RecordingError naming the first path that does not fit the layout.
    """
    suite_dir = Path(suite_dir)
    if not suite_dir.is_dir():
        raise RecordingError(f"{suite_dir}: recordings folder not found")
    found: list[RecordingFile] = []
    for world_dir in sorted(suite_dir.iterdir()):
        if _ignored(world_dir):
            continue
        if not world_dir.is_dir():
            raise RecordingError(f"{world_dir}: expected a folder named after a world")
        for task_dir in sorted(world_dir.iterdir()):
            if _ignored(task_dir):
                continue
            if not task_dir.is_dir():
                raise RecordingError(f"{task_dir}: expected a folder named after a task")
            for path in sorted(task_dir.iterdir()):
                if _ignored(path):
                    continue
                fmt = recording_format(path)
                if fmt is None:
                    raise RecordingError(
                        f"{path}: not a recording (expected .csv, .parquet, .bag or a ROS 2 "
                        "bag folder)"
                    )
                found.append(RecordingFile(path, world_dir.name, task_dir.name, fmt))
    return found


def read_recording(
    item: RecordingFile, num_beams: int = 72, max_range_m: float = 10.0
) -> Recording:
    """Read one recording in its own format."""
    if item.fmt == "rosbag":
        return read_rosbag(item.path, world=item.world, task_id=item.task_id,
                           num_beams=num_beams, max_range_m=max_range_m)
    source = "teleop" if item.fmt == "teleop" else "csv"
    return read_pose_log(item.path, world=item.world, task_id=item.task_id, source=source)
