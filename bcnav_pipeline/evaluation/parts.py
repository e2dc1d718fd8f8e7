"""One evaluation unit's results on disk: a part file per unit
(``stages/evaluate/<suite>/units/<method>-seed-<k>.parquet``, ``<method>.parquet`` for a method
without training), from which the stage builds ``trials.parquet`` and the ``eval_rollouts``
dataset whether the unit was computed in this run or carried over from the last one.

A part holds one row per trial, in the order the unit's jobs produced them: the trial's
:class:`~bcnav_pipeline.evaluation.trials.TrialRecord` fields but the trajectory, plus what the
rollout episode needs (start pose, goal, trial seed, the control-rate poses and commands,
flattened). ``traj_x_m``/``traj_y_m`` are the poses' first two columns, so they are rebuilt from
the poses. Every value is stored exactly (float64), so a part read back gives the same table
rows and episodes as the rollouts that wrote it.
"""

from __future__ import annotations

from dataclasses import asdict, fields
from pathlib import Path

import numpy as np
import pandas as pd

from bcnav_pipeline.evaluation.plan import EvalUnit
from bcnav_pipeline.evaluation.trials import TrialRecord
from bcnav_pipeline.evaluation.worker import TrialRollout

_TRAJECTORY = ("traj_x_m", "traj_y_m")
_RECORD_FIELDS = tuple(f.name for f in fields(TrialRecord) if f.name not in _TRAJECTORY)
_EXTRA = ("start", "goal", "trial_seed", "poses", "commands")
PART_COLUMNS = (*_RECORD_FIELDS, *_EXTRA)


def units_dir(suite: str) -> str:
    """The declared output folder holding a suite's part files."""
    return f"stages/evaluate/{suite}/units"


def part_path(unit: EvalUnit) -> str:
    """The project-relative part file of ``unit``."""
    name = unit.method if unit.seed is None else f"{unit.method}-seed-{unit.seed}"
    return f"{units_dir(unit.suite)}/{name}.parquet"


def write_part(path: Path, rollouts: list[TrialRollout]) -> None:
    """Write a unit's rollouts (in order) to ``path``."""
    rows = []
    for r in rollouts:
        record = asdict(r.record)
        rows.append({
            **{k: record[k] for k in _RECORD_FIELDS},
            "start": [float(v) for v in r.start],
            "goal": [float(v) for v in r.goal],
            "trial_seed": int(r.trial_seed),
            "poses": np.asarray(r.poses, dtype=np.float64).reshape(-1).tolist(),
            "commands": np.asarray(r.commands, dtype=np.float64).reshape(-1).tolist(),
        })
    pd.DataFrame(rows, columns=list(PART_COLUMNS)).to_parquet(path, index=False)


def read_part(path: Path) -> list[TrialRollout]:
    """The rollouts :func:`write_part` wrote to ``path``, in order."""
    table = pd.read_parquet(path)
    missing = [c for c in PART_COLUMNS if c not in table.columns]
    if missing:
        raise ValueError(f"{path}: missing columns {missing}")
    out = []
    for row in table.to_dict("records"):
        poses = np.asarray(row["poses"], dtype=np.float64).reshape(-1, 3)
        commands = np.asarray(row["commands"], dtype=np.float64).reshape(-1, 2)
        values = {k: row[k] for k in _RECORD_FIELDS}
        record = TrialRecord(**{k: v.item() if isinstance(v, np.generic) else v
                                for k, v in values.items()},
                             traj_x_m=poses[:, 0].tolist(), traj_y_m=poses[:, 1].tolist())
        out.append(TrialRollout(
            record=record,
            start=tuple(float(v) for v in row["start"]),  # type: ignore[arg-type]
            goal=tuple(float(v) for v in row["goal"]),  # type: ignore[arg-type]
            trial_seed=int(row["trial_seed"]), poses=poses, commands=commands,
        ))
    return out
