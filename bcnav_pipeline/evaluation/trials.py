"""The trials table: one row per evaluation trial (what ``evaluate`` writes to
``stages/evaluate/<suite>/trials.parquet`` and ``report`` reads).

Columns (see :data:`TRIAL_COLUMNS`; units in the names):

=========================  ========  =========================================================
suite                      str       suite name, e.g. ``simple``
world                      str       world name, e.g. ``simple_test``
world_role                 str       ``train`` or ``test`` (which world of the suite)
task_id                    str       task name within the world (an ``eval`` task)
method                     str       method id (see :mod:`bcnav_pipeline.evaluation.methods`)
seed                       int       training seed of the checkpoint (0 for the planner)
trial                      int       trial index k; same k = same start jitter and sensor noise
success                    bool      ended within the success radius of the goal
collided                   bool      ended by a collision
timed_out                  bool      ran out of the decision (or equivalent time) budget
decision_steps             int       decisions taken (control steps / steps per decision for
                                     end-to-end methods, rounded up)
path_length_m              float     length of the driven path [m]
time_s                     float     simulated time [s]
min_target_clearance_m     float     minimum distance from the robot centre to the surface of
                                     a target-labelled obstacle [m] (inf if none in the world)
min_other_clearance_m      float     the same for every other obstacle, walls included [m]
targets_passed             int       target groups the average human demonstration of the task
                                     passes (:mod:`bcnav_pipeline.evaluation.clearance`)
targets_same_side          int       of those, the ones this trial passes on the same side
inv_mhd                    float     1 / modified Hausdorff distance to the average human
                                     demonstration [1/m]; NaN for unsuccessful trials
traj_x_m, traj_y_m         list      the driven trajectory at the control rate [m]
=========================  ========  =========================================================
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
import pandas as pd

TRIAL_COLUMNS: dict[str, str] = {
    "suite": "str",
    "world": "str",
    "world_role": "str",
    "task_id": "str",
    "method": "str",
    "seed": "int64",
    "trial": "int64",
    "success": "bool",
    "collided": "bool",
    "timed_out": "bool",
    "decision_steps": "int64",
    "path_length_m": "float64",
    "time_s": "float64",
    "min_target_clearance_m": "float64",
    "min_other_clearance_m": "float64",
    "targets_passed": "int64",
    "targets_same_side": "int64",
    "inv_mhd": "float64",
    "traj_x_m": "object",
    "traj_y_m": "object",
}

WORLD_ROLES = ("train", "test")
SORT_KEYS = ["suite", "world_role", "world", "task_id", "method", "seed", "trial"]


@dataclass
class TrialRecord:
    """One trial's outcome, as the rollout runner returns it."""

    suite: str
    world: str
    world_role: str
    task_id: str
    method: str
    seed: int
    trial: int
    success: bool
    collided: bool
    timed_out: bool
    decision_steps: int
    path_length_m: float
    time_s: float
    min_target_clearance_m: float
    min_other_clearance_m: float = math.inf
    targets_passed: int = 0
    targets_same_side: int = 0
    inv_mhd: float = math.nan
    traj_x_m: list[float] = field(default_factory=list)
    traj_y_m: list[float] = field(default_factory=list)


def trials_frame(records: list[TrialRecord]) -> pd.DataFrame:
    """A validated trials table from records, rows in :data:`SORT_KEYS` order."""
    df = pd.DataFrame([asdict(r) for r in records], columns=list(TRIAL_COLUMNS))
    return validate_trials(df)


def validate_trials(df: pd.DataFrame, source: str = "trials table") -> pd.DataFrame:
    """Check columns and values, coerce dtypes, and sort; raises ValueError naming ``source``
    and the problem (missing columns, an unknown world role, a trajectory of unequal x/y)."""
    missing = [c for c in TRIAL_COLUMNS if c not in df.columns]
    if missing:
        raise ValueError(f"{source}: missing columns {missing}")
    out = df[list(TRIAL_COLUMNS)].copy()
    for col, dtype in TRIAL_COLUMNS.items():
        if dtype == "object":
            out[col] = [np.asarray(v, dtype=np.float64).tolist() for v in out[col]]
        elif dtype == "str":
            out[col] = out[col].astype(str)
        else:
            out[col] = out[col].astype(dtype)
    bad_roles = sorted(set(out["world_role"]) - set(WORLD_ROLES))
    if bad_roles:
        raise ValueError(f"{source}: world_role must be one of {WORLD_ROLES}, got {bad_roles}")
    unequal = [i for i, (x, y) in enumerate(zip(out["traj_x_m"], out["traj_y_m"]))
               if len(x) != len(y)]
    if unequal:
        raise ValueError(f"{source}: row {unequal[0]}: traj_x_m and traj_y_m differ in length")
    return out.sort_values(SORT_KEYS, kind="stable").reset_index(drop=True)


def trajectory_xy(row: pd.Series) -> np.ndarray:
    """The trajectory of one trials-table row as an (T, 2) array [m]."""
    return np.stack([np.asarray(row["traj_x_m"], float), np.asarray(row["traj_y_m"], float)],
                    axis=1).reshape(-1, 2)
