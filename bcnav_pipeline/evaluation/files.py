"""Where ``evaluate`` reads its human references and writes its trials, and how both are read
back (by ``evaluate``, the report and the study). Problems with an input raise ``ValueError``
naming the file and the problem.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from bcnav_pipeline.constants import OBS_STATE
from bcnav_pipeline.evaluation.trials import validate_trials


def trials_path(suite: str) -> str:
    """Where ``evaluate`` writes a suite's trials table (relative to the project root)."""
    return f"stages/evaluate/{suite}/trials.parquet"


def human_eval_path(suite: str) -> str:
    return f"datasets/{suite}/human_eval_raw"


def load_trials(path: Path) -> pd.DataFrame:
    """A trials parquet file, validated (see :mod:`bcnav_pipeline.evaluation.trials`)."""
    try:
        df = pd.read_parquet(path)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: cannot read the trials table: {exc}") from None
    return validate_trials(df, source=str(path))


def load_human_demos(dataset_root: Path) -> dict[tuple[str, str], list[np.ndarray]]:
    """(world, task_id) -> xy paths (T, 2) [m] of every episode in a LeRobot dataset (the
    ``observation.state`` x, y columns), episodes in dataset order."""
    from bcnav_pipeline.data.reader import read_episodes

    demos: dict[tuple[str, str], list[np.ndarray]] = {}
    for episode in read_episodes(Path(dataset_root), keys=[OBS_STATE]):
        meta = episode.metadata
        if meta.task_id is None:
            continue
        xy = np.asarray(episode.frames[OBS_STATE], dtype=np.float64)[:, :2]
        if len(xy) >= 2:
            demos.setdefault((meta.world, meta.task_id), []).append(xy)
    return demos
