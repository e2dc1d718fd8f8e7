"""Glue between a phase's job list and a stage context (progress, records, input errors)."""

from __future__ import annotations

import time
from typing import Any

from bcnav_pipeline.policies.processor_base import ProcessorError
from bcnav_pipeline.training.checkpoint import CheckpointError
from bcnav_pipeline.training.data import TrainingDataError
from bcnav_pipeline.training.jobs import TrainJob, run_jobs
from bcnav_pipeline.training.phases import plan_jobs


class PhaseInputError(ValueError):
    """A training dataset or init checkpoint that cannot be used (bad input, not a bug)."""


def run_phase(ctx: Any, phase: str) -> None:
    """Plan and run the jobs of ``phase`` in ``ctx`` (a ``pipeline.StageContext``).

    Raises :class:`PhaseInputError` when a dataset or checkpoint cannot be used."""

    params = ctx.params
    jobs = plan_jobs(params, phase, ctx.input_path, ctx.output_path)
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
