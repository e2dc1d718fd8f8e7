"""Run a training phase in a stage: reuse unchanged runs, plan and fan out the others, record
what happened.

Every (suite, method, seed) run is a unit of the stage: one whose training data, init
checkpoint, phase params and code are unchanged since the last successful run is carried over
(``ctx.reuse``, :mod:`bcnav_pipeline.pipeline.units`) instead of trained again, so adding a
seed trains only the new seed.

The jobs are independent and seed themselves, so neither the executor nor the order of
execution changes any result; the longest are submitted first (:mod:`.job_cost`) so that a
pool's workers finish together. Small models like these are bound by per-step overhead, not
arithmetic: single-threaded jobs on every core train more models per second than one job with
every thread.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from typing import Any

from bcnav_pipeline.parallel import JobRunner
from bcnav_pipeline.policies.processor_base import ProcessorError
from bcnav_pipeline.training.checkpoint import CheckpointError
from bcnav_pipeline.training.data import TrainingDataError
from bcnav_pipeline.training.job_cost import estimated_seconds
from bcnav_pipeline.training.plan import UNIT_ENUMERATING_KEYS, PhaseUnit, phase_units, plan_jobs
from bcnav_pipeline.training.run_one import run_job

#: What a phase raises when its inputs are bad (a stage reports them as input errors).
INPUT_ERRORS: tuple[type[Exception], ...] = (TrainingDataError, CheckpointError, ProcessorError)


def unit_fingerprint(ctx: Any, unit: PhaseUnit, shared_params: Mapping[str, Any]) -> dict[str, Any]:
    """What one run's checkpoint is a function of, besides the code: the phase params, its
    suite's entry, the content of its training data and init checkpoint."""
    suite = ctx.params.slice(["suites"])["suites"][unit.suite]
    return {
        "params": {**shared_params, "suite": suite},
        "inputs": {rel: ctx.input_hash(rel) for rel in unit.inputs},
    }


def run_phase(ctx: Any, phase: str) -> None:
    """Train the units of ``phase`` that cannot be reused from the last run, in ``ctx`` (a
    stage context: params, input and output paths, reuse, progress, records); raises one of
    :data:`INPUT_ERRORS` on bad inputs."""
    params = ctx.params
    shared_params = ctx.params_slice(exclude=UNIT_ENUMERATING_KEYS)
    units = [
        unit for unit in phase_units(params, phase)
        if not ctx.reuse(unit.key, unit_fingerprint(ctx, unit, shared_params), [unit.output])
    ]
    jobs = plan_jobs(params, phase, ctx.input_path, ctx.output_path, units=units)
    for seed in params.train.seeds:
        ctx.record_seed(f"train.seed-{seed}", seed)
    workers = max(1, min(params.train.workers, ctx.workers, len(jobs)))
    started = time.perf_counter()
    total_epochs = sum(job.settings.epochs for job in jobs)
    with (
        ctx.progress(f"{phase}: epochs of {len(jobs)} runs", total=total_epochs) as bar,
        JobRunner.from_params(params.parallel, workers) as runner,
    ):
        summaries = runner.map(run_job, jobs, costs=[estimated_seconds(job) for job in jobs],
                               on_progress=bar.advance)
    ctx.record("workers", workers)
    ctx.record("wall_seconds", round(time.perf_counter() - started, 3))
    ctx.record(
        "runs",
        sorted(summaries, key=lambda s: (s["suite"], s["method"], s["seed"])),
    )
