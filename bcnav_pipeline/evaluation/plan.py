"""Which evaluation jobs a run has: one per (suite, world, eval task, method, training seed)
and chunk of trial indices, as plain picklable data (:class:`EvalJob`), grouped into units of
reuse (:class:`EvalUnit`: one per suite, method and training seed).

A method's checkpoint comes from :data:`CHECKPOINT_OF`; the planner and the human route need
none and run once, whatever ``train.seeds`` is: one unit with no seed, whose rows carry
:data:`UNTRAINED_SEED`. The human route has no job on a task without held-out demonstrations.
Every trial seeds itself from (evaluation seed, world, task, trial index) alone
(:func:`~bcnav_pipeline.evaluation.rollout.trial_rngs`), so a unit's results do not depend on
which other units the plan has. :func:`job_costs` ranks the jobs for a pool (longest first).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bcnav_pipeline.config import EXECUTION_KEYS, EvaluateParams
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
    methods.BC_SEPARATE: ("finetune", "bc_separate"),
    methods.BOJARSKI: ("finetune", "bojarski"),
    methods.PFEIFFER: ("finetune", "pfeiffer"),
    methods.PLANNER: None,
    methods.HUMAN_ROUTE: None,
}

#: Trials per job: small enough to balance the pool, large enough to amortise the job.
TRIALS_PER_JOB = 10

#: The ``seed`` column of the rows of a method without training (the planner): it runs once, the
#: same whatever ``train.seeds`` holds.
UNTRAINED_SEED = 0

#: The params evaluate's results depend on: the stage's fingerprint, and all that a job carries
#: (not the execution keys: a resumed run may use other workers or another executor).
EVALUATE_PARAMS = ("suites", "sim", "nav", "features", "actions",
                   *(f"evaluate.{key}" for key in EvaluateParams.model_fields
                     if f"evaluate.{key}" not in EXECUTION_KEYS),
                   "train.seeds", "train.methods")

#: Params keys that only say which units the stage has (suites, methods, training seeds): none
#: of them is part of one unit's result, whose own suite, method and seed are in its key.
UNIT_ENUMERATING_KEYS = ("suites", "train.seeds", "train.methods", "evaluate.methods")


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
class EvalUnit:
    """A unit of reuse of the ``evaluate`` stage: every trial of one method (and training seed)
    in one suite. ``seed`` is None for a method without training (one unit whatever the seeds);
    ``checkpoint`` is the project-relative checkpoint folder it runs, or None."""

    suite: str
    method: str
    seed: int | None
    checkpoint: str | None

    @property
    def key(self) -> str:
        return unit_key(self.suite, self.method, self.seed)

    @property
    def job_seed(self) -> int:
        """The training seed its jobs and rows carry."""
        return UNTRAINED_SEED if self.seed is None else self.seed


def unit_key(suite: str, method: str, seed: int | None) -> str:
    """``<suite>/<method>/seed-<k>``, or ``<suite>/<method>`` for a method without training."""
    return f"{suite}/{method}" if seed is None else f"{suite}/{method}/seed-{seed}"


def eval_units(params: Any) -> list[EvalUnit]:
    """The units of a run, by suite, then method (report order), then training seed."""
    units = []
    evaluated = evaluable_methods(params)
    for suite in params.suites:
        for method in evaluated:
            if CHECKPOINT_OF[method] is None:
                units.append(EvalUnit(suite, method, None, None))
                continue
            for seed in params.train.seeds:
                units.append(EvalUnit(suite, method, int(seed),
                                      checkpoint_dir(method, suite, int(seed))))
    return units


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
    def unit(self) -> str:
        """The key of the :class:`EvalUnit` this job belongs to."""
        return unit_key(self.suite, self.method,
                        None if CHECKPOINT_OF[self.method] is None else self.seed)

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
    passes ``ctx.input_path``). The planner runs once, its jobs carrying
    :data:`UNTRAINED_SEED`. Jobs are ordered by suite, world (train, test), task, method and
    seed; :meth:`EvalJob.unit` says which unit each belongs to."""
    data = params.nested_slice(EVALUATE_PARAMS)
    n = params.evaluate.trials_per_task
    chunks = [tuple(range(k, min(k + trials_per_job, n))) for k in range(0, n, trials_per_job)]
    jobs = []
    units = eval_units(params)
    for suite, pair in params.suites.items():
        of_suite = [unit for unit in units if unit.suite == suite]
        for role, world_name in (("train", pair.train_world), ("test", pair.test_world)):
            world = load_world(world_name)
            for task_id in sorted(world.tasks_of_kind("eval")):
                ref = references.get((world_name, task_id))
                ref_t = tuple(map(tuple, np.asarray(ref, float).tolist())) if ref is not None \
                    else None
                for unit in of_suite:
                    if unit.method == methods.HUMAN_ROUTE and ref_t is None:
                        continue
                    ckpt = None if unit.checkpoint is None \
                        else str(resolve_checkpoint(unit.checkpoint))
                    jobs += [EvalJob(
                        suite=suite, world_role=role, world=world_name, task_id=task_id,
                        method=unit.method, seed=unit.job_seed, trials=chunk, checkpoint=ckpt,
                        reference_xy=ref_t, params=data,
                    ) for chunk in chunks]
    return jobs


def job_costs(jobs: list[EvalJob]) -> list[float]:
    """1 for the end-to-end baselines' jobs (they scan and run the network at every control
    tick, so theirs are the longest), 0 for the others: submitting the long jobs first keeps a
    pool's workers from finishing on one of them alone. Results do not depend on it."""
    return [1.0 if job.method in methods.END_TO_END else 0.0 for job in jobs]
