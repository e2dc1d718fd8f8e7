"""The held-out human demonstrations as the reference row: one pseudo-trial per demonstration,
in the trials-table schema (method ``human``), so the report summarises them like a method.

Each demonstration is compared with the average of the task's *other* held-out demonstrations
(leave-one-out): a demonstration inside the average it is compared with would flatter the
similarity. Its inverse MHD is the ceiling a rollout can be expected to reach; its clearances
and passing sides are what the behaviour being taught looks like. A task with a single held-out
demonstration gives no inverse MHD and no passing sides. Pure numpy/pandas, no I/O.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from bcnav_pipeline.evaluation import clearance
from bcnav_pipeline.evaluation.methods import HUMAN
from bcnav_pipeline.evaluation.metrics import (
    average_demonstration,
    path_length_m,
    trajectory_inverse_mhd,
)
from bcnav_pipeline.evaluation.trials import TrialRecord, trials_frame
from bcnav_pipeline.worlds.model import World


def human_trials(
    demos: Mapping[tuple[str, str], list[np.ndarray]],
    worlds: Mapping[str, World],
    roles: Mapping[str, tuple[str, str]],
    *,
    n_points: int = 200,
    robot_width_m: float = 0.67,
) -> pd.DataFrame:
    """Pseudo-trials of the held-out demonstrations (module docstring). ``demos``: (world,
    task) -> xy paths (T, 2); ``roles``: world -> (suite, world role); worlds not in ``roles``
    are left out."""
    records = []
    for (world_name, task_id), paths in sorted(demos.items()):
        if world_name not in roles:
            continue
        suite, role = roles[world_name]
        world = worlds[world_name]
        groups = clearance.target_groups(world, robot_width_m)
        for k, path in enumerate(paths):
            others = [p for j, p in enumerate(paths) if j != k]
            inv, n_passed, n_same = math.nan, 0, 0
            if others:
                reference = average_demonstration(others, n_points)
                inv = trajectory_inverse_mhd(path, reference, n_points)
                n_passed, n_same = clearance.same_side_counts(
                    path, clearance.passed_groups(reference, groups))
            clear = clearance.path_clearance(world, path)
            records.append(TrialRecord(
                suite=suite, world=world_name, world_role=role, task_id=task_id, method=HUMAN,
                seed=0, trial=k, success=True, collided=False, timed_out=False, decision_steps=0,
                path_length_m=path_length_m(path), time_s=math.nan,
                min_target_clearance_m=clear.target_m, min_other_clearance_m=clear.other_m,
                targets_passed=n_passed, targets_same_side=n_same, inv_mhd=inv,
                traj_x_m=np.asarray(path)[:, 0].tolist(), traj_y_m=np.asarray(path)[:, 1].tolist(),
            ))
    return trials_frame(records)
