"""Running one evaluation job in whatever process receives it: its trials, one after the other,
with the process's cached world (:mod:`bcnav_pipeline.parallel.world_cache`) and policy.

:func:`run_job` is the work unit the ``evaluate`` stage fans out; it returns one
:class:`TrialRollout` per trial, the same in any process and whatever the process ran before
(every trial seeds itself).
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from bcnav_pipeline import portability
from bcnav_pipeline.config import Params
from bcnav_pipeline.evaluation import clearance, controllers, methods
from bcnav_pipeline.evaluation.metrics import trajectory_inverse_mhd
from bcnav_pipeline.evaluation.plan import EvalJob
from bcnav_pipeline.evaluation.rollout import (
    RolloutSettings,
    jittered_start,
    run_velocity_trials,
    run_waypoint_trial,
    trial_rngs,
)
from bcnav_pipeline.evaluation.trials import TrialRecord
from bcnav_pipeline.parallel.world_cache import world_runtime
from bcnav_pipeline.torch_kernels import onednn_off
from bcnav_pipeline.training.checkpoint import MODEL_FILE, load_checkpoint


@dataclass
class TrialRollout:
    """A finished trial: its table row and its control-rate poses/commands."""

    record: TrialRecord
    start: tuple[float, float, float]
    goal: tuple[float, float]
    trial_seed: int
    poses: np.ndarray
    commands: np.ndarray


_POLICY_CACHE: dict[tuple[str, float], Any] = {}
_POLICY_CACHE_SIZE = 8


def _policy(path: str) -> Any:
    """A checkpoint, loaded once per process (reloaded when its weights file changes)."""
    try:
        key = (path, os.stat(os.path.join(path, MODEL_FILE)).st_mtime)
    except OSError:  # let load_checkpoint say what is wrong with the folder
        return load_checkpoint(path)
    if key not in _POLICY_CACHE:
        if len(_POLICY_CACHE) >= _POLICY_CACHE_SIZE:
            _POLICY_CACHE.pop(next(iter(_POLICY_CACHE)))
        _POLICY_CACHE[key] = load_checkpoint(path)
    return _POLICY_CACHE[key]


@contextlib.contextmanager
def _small_model_kernels() -> Iterator[None]:
    """One torch thread (a worker per core) and oneDNN off while the job runs, as in training."""
    import torch

    torch.set_num_threads(1)
    with onednn_off():
        yield


def run_job(job: EvalJob) -> list[TrialRollout]:
    """Run a job's trials, one :class:`TrialRollout` each, in trial order."""
    portability.require()
    with _small_model_kernels():
        return _run_job(job)


def _run_job(job: EvalJob) -> list[TrialRollout]:
    params = Params.model_validate(job.params)
    sim, stack = world_runtime(job.world, params.sim, params.nav)
    world = sim.world
    task = world.tasks[job.task_id]
    settings = RolloutSettings.from_params(params)
    reference = np.asarray(job.reference_xy) if job.reference_xy is not None else None
    if job.method == methods.PLANNER:
        chooser: Any = controllers.PlannerChooser(stack, params.nav, params.actions)
    elif job.method == methods.HUMAN_ROUTE:
        assert reference is not None  # plan_jobs gives it no job on a task without demos
        chooser = controllers.PlannerChooser(stack, params.nav, params.actions,
                                             route_xy_m=reference)
    elif job.method in methods.END_TO_END:
        assert job.checkpoint is not None
        controller = controllers.PolicyVelocityController(_policy(job.checkpoint),
                                                params.sim.lidar.num_beams,
                                                params.features.bearing_bins)
    else:
        assert job.checkpoint is not None
        chooser = controllers.PolicyChooser(_policy(job.checkpoint), stack, params.actions,
                                  masked=job.method == methods.BC_MASKED)
    passed = [] if reference is None else clearance.passed_groups(
        reference, clearance.target_groups(world, params.sim.robot.width_m))
    goal = np.asarray(task.goal_xy_m, dtype=np.float64)
    starts, noise_rngs = [], []
    for k in job.trials:
        start_rng, noise_rng = trial_rngs(params.evaluate.seed, job.world, job.task_id, k)
        starts.append(jittered_start(task, params.evaluate, start_rng,
                                     lambda pose: stack.local_planner.is_pose_free(pose)))
        noise_rngs.append(noise_rng)
    if job.method in methods.END_TO_END:
        lockstep = sim.kinematic_model() is not None  # else one trial at a time
        batches = [slice(None)] if lockstep else [slice(i, i + 1) for i in range(len(starts))]
        outcomes = [outcome for batch in batches for outcome in run_velocity_trials(
            sim, controller, starts[batch], goal, settings, noise_rngs[batch])]
    else:
        outcomes = [run_waypoint_trial(sim, stack, chooser, start, goal, settings, noise_rng)
                    for start, noise_rng in zip(starts, noise_rngs, strict=True)]
    out = []
    for k, start, outcome in zip(job.trials, starts, outcomes, strict=True):
        clear = clearance.path_clearance(world, outcome.poses[:, :2])
        n_passed, n_same = clearance.same_side_counts(outcome.poses[:, :2], passed)
        inv = math.nan
        if outcome.success and reference is not None and len(outcome.poses) >= 2:
            inv = trajectory_inverse_mhd(outcome.poses[:, :2], reference,
                                         params.evaluate.path_resample_points)
        record = TrialRecord(
            suite=job.suite, world=job.world, world_role=job.world_role, task_id=job.task_id,
            method=job.method, seed=job.seed, trial=k, success=outcome.success,
            collided=outcome.collided, timed_out=outcome.timed_out,
            decision_steps=outcome.decision_steps, path_length_m=outcome.path_length_m,
            time_s=outcome.time_s,
            min_target_clearance_m=clear.target_m, min_other_clearance_m=clear.other_m,
            targets_passed=n_passed, targets_same_side=n_same,
            inv_mhd=inv, traj_x_m=outcome.poses[:, 0].tolist(),
            traj_y_m=outcome.poses[:, 1].tolist(),
        )
        out.append(TrialRollout(record=record, start=start, goal=tuple(task.goal_xy_m),
                                trial_seed=k, poses=outcome.poses, commands=outcome.commands))
    return out
