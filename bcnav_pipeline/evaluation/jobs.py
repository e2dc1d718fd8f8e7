"""Evaluation work units and where they run (a process pool, or Ray).

A job is one (suite, world, task, method, training seed) with its list of trial indices: a
worker builds the world's simulation and navigation stack once (cached per process), loads the
checkpoint once, and runs the trials. Jobs are plain picklable data; results come back in job
order whatever the executor, so the trials table is identical for any number of workers.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bcnav_pipeline import portability
from bcnav_pipeline.evaluation import methods as Mth
from bcnav_pipeline.evaluation.metrics import trajectory_inverse_mhd
from bcnav_pipeline.evaluation.trials import TrialRecord

logger = logging.getLogger(__name__)

#: method -> (training phase, trained method) of the checkpoint it runs; None: no checkpoint.
CHECKPOINT_OF: dict[str, tuple[str, str] | None] = {
    Mth.PROPOSED: ("finetune", "bc"),
    Mth.BC_MASKED: ("finetune", "bc"),
    Mth.BC_PRETRAIN_ONLY: ("pretrain", "bc"),
    Mth.BC_HUMAN_ONLY: ("finetune", "bc_human_only"),
    Mth.BOJARSKI: ("finetune", "bojarski"),
    Mth.PFEIFFER: ("finetune", "pfeiffer"),
    Mth.PLANNER: None,
}


def checkpoint_dir(method: str, suite: str, seed: int) -> str | None:
    """The checkpoint folder (relative to the project root) a method is evaluated with."""
    from bcnav_pipeline.training.layout import run_dir

    source = CHECKPOINT_OF[method]
    return None if source is None else run_dir(source[0], suite, source[1], seed)


def evaluable_methods(params: Any) -> list[str]:
    """``evaluate.methods`` whose checkpoints the training params produce, in report order."""
    trained = set(params.train.methods)
    out = []
    for method in params.evaluate.methods:
        source = CHECKPOINT_OF[method]
        if source is None or source[1] in trained:
            out.append(method)
        else:
            logger.warning("evaluate: %s left out: train.methods lacks %s", method, source[1])
    return Mth.ordered(out)


@dataclass(frozen=True)
class EvalJob:
    """One worker task. ``checkpoint``: absolute folder or None; ``reference_xy``: the
    average human demonstration of the task (for the inverse MHD) or None."""

    suite: str
    world_role: str
    world: str
    task_id: str
    method: str
    seed: int
    trials: tuple[int, ...]
    checkpoint: str | None
    reference_xy: tuple[tuple[float, float], ...] | None
    params: dict[str, Any] = field(repr=False, hash=False, compare=False, default_factory=dict)


@dataclass
class TrialRollout:
    """A finished trial: its table row and its control-rate poses/commands."""

    record: TrialRecord
    start: tuple[float, float, float]
    goal: tuple[float, float]
    trial_seed: int
    poses: np.ndarray
    commands: np.ndarray


#: Trials per job: small enough to balance the pool, large enough to amortise the job.
TRIALS_PER_JOB = 10


def plan_jobs(
    params: Any,
    references: dict[tuple[str, str], np.ndarray],
    resolve_checkpoint: Callable[[str], str],
    trials_per_job: int = TRIALS_PER_JOB,
) -> list[EvalJob]:
    """Jobs for every suite, world (train, test), eval task, method and training seed, each
    with up to ``trials_per_job`` consecutive trial indices.

    ``resolve_checkpoint`` maps a relative checkpoint folder to an absolute one (a stage
    passes ``ctx.input_path``). The planner runs once, under the first training seed."""
    from bcnav_pipeline.worlds import load_world

    data = params.model_dump(mode="json")
    n = params.evaluate.trials_per_task
    chunks = [tuple(range(k, min(k + trials_per_job, n))) for k in range(0, n, trials_per_job)]
    jobs = []
    for suite, pair in params.suites.items():
        for role, world_name in (("train", pair.train_world), ("test", pair.test_world)):
            world = load_world(world_name)
            for task_id in sorted(world.tasks_of_kind("eval")):
                ref = references.get((world_name, task_id))
                ref_t = tuple(map(tuple, np.asarray(ref, float).tolist())) if ref is not None \
                    else None
                for method in evaluable_methods(params):
                    seeds = params.train.seeds[:1] if CHECKPOINT_OF[method] is None \
                        else params.train.seeds
                    for seed in seeds:
                        rel = checkpoint_dir(method, suite, seed)
                        ckpt = None if rel is None else str(resolve_checkpoint(rel))
                        jobs += [EvalJob(
                            suite=suite, world_role=role, world=world_name, task_id=task_id,
                            method=method, seed=int(seed), trials=chunk, checkpoint=ckpt,
                            reference_xy=ref_t, params=data,
                        ) for chunk in chunks]
    return jobs


# ---------------------------------------------------------------------------------------------
# The worker side
# ---------------------------------------------------------------------------------------------

_WORLD_CACHE: dict[tuple[str, str], tuple[Any, Any]] = {}
_POLICY_CACHE: dict[tuple[str, float], Any] = {}
_CACHE_SIZE = 8


def _world_runtime(world_name: str, params: Any) -> tuple[Any, Any]:
    """(Simulation, NavStack) of a world, built once per process for the same world file and
    sim/nav params."""
    import json

    from bcnav_pipeline.worlds import load_world

    world = load_world(world_name)
    key = (world_name, json.dumps([world.model_dump(mode="json"),
                                   params.sim.model_dump(mode="json"),
                                   params.nav.model_dump(mode="json")], sort_keys=True))
    if key not in _WORLD_CACHE:
        from bcnav_pipeline.nav.stack import NavStack
        from bcnav_pipeline.sim import Simulation

        if len(_WORLD_CACHE) >= _CACHE_SIZE:
            old_key = next(iter(_WORLD_CACHE))
            _WORLD_CACHE.pop(old_key)[0].close()
        _WORLD_CACHE[key] = (Simulation(world, params.sim, seed=0),
                             NavStack.build(world, params.nav, params.sim))
    return _WORLD_CACHE[key]


def _policy(path: str) -> Any:
    """A checkpoint, loaded once per process (reloaded when its weights file changes)."""
    from bcnav_pipeline.training.checkpoint import MODEL_FILE, load_checkpoint

    try:
        key = (path, os.stat(os.path.join(path, MODEL_FILE)).st_mtime)
    except OSError:  # let load_checkpoint say what is wrong with the folder
        return load_checkpoint(path)
    if key not in _POLICY_CACHE:
        if len(_POLICY_CACHE) >= _CACHE_SIZE:
            _POLICY_CACHE.pop(next(iter(_POLICY_CACHE)))
        _POLICY_CACHE[key] = load_checkpoint(path)
    return _POLICY_CACHE[key]


@contextlib.contextmanager
def _small_model_kernels() -> Iterator[None]:
    """One torch thread (a worker per core), and oneDNN off while the job runs: for these
    batch-of-one forwards its per-call set-up costs more than the arithmetic (bc's convolution:
    ~75 vs ~37 us), and training runs without it too (``training/loop.py``)."""
    import torch

    torch.set_num_threads(1)
    previous = torch.backends.mkldnn.enabled
    torch.backends.mkldnn.enabled = False
    try:
        yield
    finally:
        torch.backends.mkldnn.enabled = previous


def run_job(job: EvalJob) -> list[TrialRollout]:
    """Run a job's trials (in whatever process this is)."""
    portability.require()
    with _small_model_kernels():
        return _run_job(job)


def _run_job(job: EvalJob) -> list[TrialRollout]:
    from bcnav_pipeline.config import Params
    from bcnav_pipeline.evaluation import controllers as C
    from bcnav_pipeline.evaluation.rollout import (
        RolloutSettings,
        jittered_start,
        min_target_clearance_m,
        run_velocity_trial,
        run_waypoint_trial,
        trial_rngs,
    )

    params = Params.model_validate(job.params)
    sim, stack = _world_runtime(job.world, params)
    world = sim.world
    task = world.tasks[job.task_id]
    settings = RolloutSettings.from_params(params)
    if job.method == Mth.PLANNER:
        chooser: Any = C.PlannerChooser(stack, params.nav, params.actions)
    elif job.method in Mth.END_TO_END:
        assert job.checkpoint is not None
        controller = C.PolicyVelocityController(_policy(job.checkpoint),
                                                params.sim.lidar.num_beams,
                                                params.features.bearing_bins)
    else:
        assert job.checkpoint is not None
        chooser = C.PolicyChooser(_policy(job.checkpoint), stack, params.actions,
                                  masked=job.method == Mth.BC_MASKED)
    reference = np.asarray(job.reference_xy) if job.reference_xy is not None else None
    out = []
    for k in job.trials:
        start_rng, noise_rng = trial_rngs(params.evaluate.seed, job.world, job.task_id, k)
        start = jittered_start(task, params.evaluate, start_rng,
                               lambda pose: stack.local_planner.is_pose_free(pose))
        goal = np.asarray(task.goal_xy_m, dtype=np.float64)
        if job.method in Mth.END_TO_END:
            outcome = run_velocity_trial(sim, controller, start, goal, settings, noise_rng)
        else:
            outcome = run_waypoint_trial(sim, stack, chooser, start, goal, settings, noise_rng)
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
            min_target_clearance_m=min_target_clearance_m(world, outcome.poses),
            inv_mhd=inv, traj_x_m=outcome.poses[:, 0].tolist(),
            traj_y_m=outcome.poses[:, 1].tolist(),
        )
        out.append(TrialRollout(record=record, start=start, goal=tuple(task.goal_xy_m),
                                trial_seed=k, poses=outcome.poses, commands=outcome.commands))
    return out


def submission_order(jobs: Sequence[EvalJob]) -> list[int]:
    """Job indices, end-to-end baselines first (they scan and run the network at every control
    tick, so their jobs are the longest), else in plan order: submitting the long jobs first
    keeps a pool's workers from finishing on one of them alone. Results do not depend on it."""
    return sorted(range(len(jobs)), key=lambda i: jobs[i].method not in Mth.END_TO_END)


def run_jobs(
    jobs: Sequence[EvalJob],
    *,
    executor: str = "process",
    workers: int = 1,
    ray_address: str | None = None,
    on_done: Callable[[EvalJob], None] | None = None,
) -> list[list[TrialRollout]]:
    """Results of ``jobs`` in job order: in this process (``workers == 1``), a process pool,
    or Ray (``executor='ray'``; ``ray_address`` None starts a local instance)."""
    if executor == "ray":
        return _run_ray(jobs, ray_address, on_done)
    if executor != "process":
        raise ValueError(f"unknown executor {executor!r}; use 'process' or 'ray'")
    results: list[list[TrialRollout]] = []
    if workers <= 1 or len(jobs) <= 1:
        for job in jobs:
            results.append(run_job(job))
            if on_done:
                on_done(job)
        return results
    import multiprocessing as mp

    order = submission_order(jobs)
    slots: list[list[TrialRollout] | None] = [None] * len(jobs)
    with ProcessPoolExecutor(max_workers=min(workers, len(jobs)),
                             mp_context=mp.get_context("spawn")) as pool:
        for index, result in zip(order, pool.map(run_job, [jobs[i] for i in order], chunksize=1)):
            slots[index] = result
            if on_done:
                on_done(jobs[index])
    assert all(r is not None for r in slots)
    return slots  # type: ignore[return-value]


def _run_ray(jobs: Sequence[EvalJob], address: str | None,
             on_done: Callable[[EvalJob], None] | None) -> list[list[TrialRollout]]:
    try:
        import ray
    except ImportError as exc:
        raise RuntimeError(
            "evaluate.executor is 'ray' but ray is not installed (pip install 'ray[default]')"
        ) from exc
    started = False
    if not ray.is_initialized():
        ray.init(address=address, include_dashboard=False, log_to_driver=False,
                 runtime_env={"env_vars": {"PYTHONPATH": os.environ.get("PYTHONPATH", ""),
                                           **portability.worker_environment()}})
        started = True
    try:
        remote = ray.remote(num_cpus=1)(run_job)
        order = submission_order(jobs)
        refs: list[Any] = [None] * len(jobs)
        for i in order:
            refs[i] = remote.remote(jobs[i])
        results = []
        for job, ref in zip(jobs, refs):
            results.append(ray.get(ref))
            if on_done:
                on_done(job)
        return results
    finally:
        if started:
            ray.shutdown()
