"""Glue between a phase's units and a stage context: reuse, progress, records, input errors.

Every (suite, method, seed) run is a unit of the stage: one whose training data, init
checkpoint, phase params and code are unchanged since the last successful run is carried over
(``ctx.reuse``) instead of trained again, so adding a seed trains only the new seed.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

from bcnav_pipeline.config import Params
from bcnav_pipeline.policies.processor_base import ProcessorError
from bcnav_pipeline.training.checkpoint import CheckpointError
from bcnav_pipeline.training.data import TrainingDataError
from bcnav_pipeline.training.jobs import TrainJob, run_jobs
from bcnav_pipeline.training.phases import UNIT_ENUMERATING_KEYS, PhaseUnit, phase_units, plan_jobs


class PhaseInputError(ValueError):
    """A training dataset or init checkpoint that cannot be used (bad input, not a bug)."""


class _Bar(Protocol):
    def advance(self, amount: int = 1) -> None: ...


class PhaseContext(Protocol):
    """What :func:`run_phase` uses of a stage context (``pipeline.StageContext``)."""

    params: Params
    input_path: Callable[[str], Path]
    output_path: Callable[[str], Path]
    workers: int

    def record(self, key: str, value: Any) -> None: ...
    def record_seed(self, key: str, value: Any) -> None: ...
    def progress(self, description: str, total: int | None = None) -> contextlib.AbstractContextManager[_Bar]: ...
    def input_hash(self, rel: str) -> str | None: ...
    def params_slice(self, exclude: Iterable[str] = ()) -> dict[str, Any]: ...
    def reuse(self, unit_key: str, unit_fingerprint: Mapping[str, Any], outputs: Sequence[str]) -> bool: ...


def unit_fingerprint(ctx: PhaseContext, unit: PhaseUnit, shared_params: Mapping[str, Any]) -> dict[str, Any]:
    """What one run's checkpoint is a function of, besides the code: the phase params, its
    suite's entry, the content of its training data and init checkpoint."""
    suite = ctx.params.slice(["suites"])["suites"][unit.suite]
    return {
        "params": {**shared_params, "suite": suite},
        "inputs": {rel: ctx.input_hash(rel) for rel in unit.inputs},
    }


def run_phase(ctx: PhaseContext, phase: str) -> None:
    """Train the units of ``phase`` that cannot be reused from the last run.

    Raises :class:`PhaseInputError` when a dataset or checkpoint cannot be used."""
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
    summaries: list[dict[str, Any]] = []
    total_epochs = sum(job.settings.epochs for job in jobs)
    with ctx.progress(f"{phase}: epochs of {len(jobs)} runs", total=total_epochs) as bar:

        def done(job: TrainJob, summary: dict[str, Any]) -> None:
            summaries.append(summary)

        try:
            run_jobs(jobs, workers=workers, on_done=done, on_epoch=bar.advance)
        except (TrainingDataError, CheckpointError, ProcessorError) as exc:
            raise PhaseInputError(f"{phase}: {exc}") from exc
    ctx.record("workers", workers)
    ctx.record("wall_seconds", round(time.perf_counter() - started, 3))
    ctx.record(
        "runs",
        sorted(summaries, key=lambda s: (s["suite"], s["method"], s["seed"])),
    )
