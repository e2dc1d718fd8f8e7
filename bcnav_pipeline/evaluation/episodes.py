"""Evaluation rollouts as LeRobot episodes (``datasets/<suite>/eval_rollouts``): one episode
per trial, one frame per control tick. No I/O: the stage writes them with
:func:`bcnav_pipeline.data.write_dataset`.
"""

from __future__ import annotations

import numpy as np

from bcnav_pipeline.constants import ACTION, OBS_STATE
from bcnav_pipeline.data import Episode, EpisodeMetadata
from bcnav_pipeline.evaluation.worker import TrialRollout

#: ``observation.state`` (x, y, yaw) and the commanded ``action`` (v, omega) of each tick; the
#: last frame (the final pose) carries a zero command.
ROLLOUT_FEATURES = {
    OBS_STATE: {"dtype": "float32", "shape": (3,), "names": ["x_m", "y_m", "yaw_rad"]},
    ACTION: {"dtype": "float32", "shape": (2,), "names": ["v_mps", "omega_radps"]},
}


def rollout_episode(rollout: TrialRollout) -> Episode:
    """The episode of one trial; its metadata names the method, seeds and outcome."""
    rec = rollout.record
    poses = np.asarray(rollout.poses, dtype=np.float32).reshape(-1, 3)
    actions = np.zeros((len(poses), 2), dtype=np.float32)
    actions[: len(rollout.commands)] = np.asarray(rollout.commands, dtype=np.float32)
    meta = EpisodeMetadata(
        world=rec.world, task_id=rec.task_id,
        start=tuple(float(v) for v in rollout.start),  # type: ignore[arg-type]
        goal=tuple(float(v) for v in rollout.goal),  # type: ignore[arg-type]
        seed=int(rollout.trial_seed), source="rollout",
        extra={"method": rec.method, "training_seed": int(rec.seed), "trial": int(rec.trial),
               "success": bool(rec.success), "collided": bool(rec.collided),
               "timed_out": bool(rec.timed_out), "decision_steps": int(rec.decision_steps)},
    )
    return Episode(frames={OBS_STATE: poses, ACTION: actions}, metadata=meta,
                   task=f"{rec.world}/{rec.task_id}/{rec.method}")
