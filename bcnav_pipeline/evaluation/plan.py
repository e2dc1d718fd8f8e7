"""Which evaluation jobs a run has: one per (suite, world, eval task, method, training seed)
and chunk of trial indices, as plain picklable data (:class:`EvalJob`).

A method's checkpoint comes from :data:`CHECKPOINT_OF`; the planner needs none and runs once,
under the first training seed. :func:`job_costs` ranks the jobs for a pool (longest first).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bcnav_pipeline.evaluation import methods
from bcnav_pipeline.training.layout import run_dir
from bcnav_pipeline.worlds import load_world

logger = logging.getLogger(__name__)

#: method -> (training phase, trained method) of the checkpoint it runs; None: no checkpoint.
CHECKPOINT_OF: dict[str, tuple[str, str] | None] = {
    methods.PROPOSED: ("finetune", "bc"),
    methods.BC_MASKED: ("finetune", "bc"),
    methods.BC_PRETRAIN_ONLY: ("pretrain", "bc"),
    methods.BC_HUMAN_ONLY: ("finetune", "bc_human_only"),
    methods.BOJARSKI: ("finetune", "bojarski"),
    methods.PFEIFFER: ("finetune", "pfeiffer"),
    methods.PLANNER: None,
}

#: Trials per job: small enough to balance the pool, large enough to amortise the job.
TRIALS_PER_JOB = 10


def checkpoint_dir(method: str, suite: str, seed: int) -> str | None:
    """The checkpoint folder (relative to the project root) a method is evaluated with."""
    source = CHECKPOINT_OF[method]
    return None if source is None else run_dir(source[0], suite, source[1], seed)


def checkpoint_phase(method: str) -> str | None:
    """The training phase whose checkpoints a method is evaluated with (``None``: untrained)."""
    source = CHECKPOINT_OF[method]
    return None if source is None else source[0]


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
    return methods.ordered(out)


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

    @property
    def key(self) -> str:
        """A name that tells this job from every other job of the same plan."""
        first, last = (self.trials[0], self.trials[-1]) if self.trials else (0, -1)
        return (f"{self.suite}/{self.world}/{self.task_id}/{self.method}/seed-{self.seed}/"
                f"trials-{first}-{last}")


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


def job_costs(jobs: list[EvalJob]) -> list[float]:
    """1 for the end-to-end baselines' jobs (they scan and run the network at every control
    tick, so theirs are the longest), 0 for the others: submitting the long jobs first keeps a
    pool's workers from finishing on one of them alone. Results do not depend on it."""
    return [1.0 if job.method in methods.END_TO_END else 0.0 for job in jobs]
