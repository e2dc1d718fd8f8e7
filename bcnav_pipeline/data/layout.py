"""Where bcnav keeps its additions inside a LeRobot v3.0 dataset folder.

* Episode metadata: extra columns of LeRobot's own per-episode table
  (``meta/episodes/chunk-*/file-*.parquet``), prefixed ``bcnav/``. LeRobot loads them (they
  are visible to ``LeRobotDataset(..., episode_filter=...)``) and they travel with a hub push.
* Dataset provenance (stage, params, package versions): ``meta/bcnav.json``. It holds only
  facts the data are a function of; when and by which commit a dataset was written is in the
  producing stage's ``stages/<stage>/run.json``.
"""

from __future__ import annotations

from pathlib import Path

INFO_FILE = "meta/info.json"
STATS_FILE = "meta/stats.json"
TASKS_FILE = "meta/tasks.parquet"
EPISODES_DIR = "meta/episodes"
DATA_DIR = "data"
PROVENANCE_FILE = "meta/bcnav.json"
CARD_FILE = "README.md"

META_PREFIX = "bcnav/"
COL_WORLD = META_PREFIX + "world"
COL_TASK_ID = META_PREFIX + "task_id"
COL_START = META_PREFIX + "start"
COL_GOAL = META_PREFIX + "goal"
COL_SEED = META_PREFIX + "seed"
COL_SOURCE = META_PREFIX + "source"
COL_EXTRA = META_PREFIX + "extra_json"


def data_files(root: Path) -> list[Path]:
    """The frame parquet files in chunk/file order."""
    return sorted((Path(root) / DATA_DIR).glob("chunk-*/file-*.parquet"))


def episode_files(root: Path) -> list[Path]:
    """LeRobot's per-episode metadata parquet files in chunk/file order."""
    return sorted((Path(root) / EPISODES_DIR).glob("chunk-*/file-*.parquet"))


def is_dataset_dir(path: Path) -> bool:
    """True when ``path`` looks like a LeRobot dataset root (has ``meta/info.json``)."""
    return (Path(path) / INFO_FILE).is_file()
