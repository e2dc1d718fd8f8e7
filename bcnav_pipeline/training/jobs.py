"""Independent training runs, described as data and executed in a process pool.

A :class:`TrainJob` is one (suite, method, seed) run: where its data and its init checkpoint
are and where its folder goes. :func:`run_jobs` runs jobs in ``workers`` processes (each with
``num_threads`` torch threads), since these small models are bound by per-step overhead, not by
arithmetic: two single-threaded processes on two cores train twice as many models per second
as one process with two threads.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import multiprocessing
from collections.abc import Callable
from concurrent import futures
from pathlib import Path
from typing import Any

import torch

from bcnav_pipeline import portability
from bcnav_pipeline.constants import (
    ACTION,
    OBS_BEARING_STACK,
    OBS_DISTANCE_STACK,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_LIDAR_STACK,
    OBS_SEMANTIC,
    OBS_SEMANTIC_STACK,
)
from bcnav_pipeline.policies import get_method
from bcnav_pipeline.training.data import FrameTable, TrainingDataError, table_from_frames
from bcnav_pipeline.training.loop import LoopSettings
from bcnav_pipeline.training.runner import summary, train_method

logger = logging.getLogger(__name__)

DECISION_KEYS = [OBS_LIDAR_STACK, OBS_SEMANTIC_STACK, OBS_BEARING_STACK, OBS_DISTANCE_STACK, ACTION]
CONTROL_KEYS = [OBS_LIDAR, OBS_SEMANTIC, OBS_GOAL, ACTION]


@dataclasses.dataclass(frozen=True)
class TrainJob:
    """One training run.

    Attributes:
        method: registered method name.
        suite: suite name (for logs and summaries).
        seed: training seed.
        data_root: LeRobot dataset folder to train on.
        out_dir: folder the checkpoint and log are written to.
        settings: loop hyper-parameters.
        config: the method's config as a dict (``None``: from ``init_checkpoint`` or defaults).
        init_checkpoint: checkpoint to initialise from (fine-tuning), or ``None``.
        validation_fraction: share of episodes held out.
        checkpoint_every: save a resumable checkpoint every this many epochs.
        num_threads: torch intra-op threads in the process running the job.
    """

    method: str
    suite: str
    seed: int
    data_root: Path
    out_dir: Path
    settings: LoopSettings
    config: dict[str, Any] | None = None
    init_checkpoint: Path | None = None
    validation_fraction: float = 0.0
    checkpoint_every: int = 10
    num_threads: int = 1


def load_table(data_root: Path, method: str) -> FrameTable:
    """The columns ``method`` trains on, read once from a LeRobot dataset folder."""
    from bcnav_pipeline.data import read_episodes

    keys = DECISION_KEYS if get_method(method).data_rate == "decision" else CONTROL_KEYS
    try:
        episodes = read_episodes(Path(data_root), keys=keys)
        return table_from_frames(episode.frames for episode in episodes)
    except (ValueError, OSError) as exc:
        raise TrainingDataError(f"{data_root}: {exc}") from exc


def run_job(
    job: TrainJob,
    table: FrameTable | None = None,
    ticks: Any | None = None,
) -> dict[str, Any]:
    """Run ``job`` (reading its data unless ``table`` is given); returns its summary.

    ``ticks``: a queue that receives one ``1`` per finished epoch (progress across processes).
    """
    portability.require()
    torch.set_num_threads(job.num_threads)
    if table is None:
        table = load_table(job.data_root, job.method)
    config = None
    if job.config is not None:
        config = get_method(job.method).config_cls().from_dict(job.config)
    result = train_method(
        job.method,
        table,
        job.settings,
        job.out_dir,
        config=config,
        init_checkpoint=job.init_checkpoint,
        validation_fraction=job.validation_fraction,
        checkpoint_every=job.checkpoint_every,
        on_epoch=(lambda record: ticks.put(1)) if ticks is not None else None,
    )
    return {"suite": job.suite, "method": job.method, "seed": job.seed, **summary(result)}


def run_jobs(
    jobs: list[TrainJob],
    workers: int = 1,
    on_done: Callable[[TrainJob, dict[str, Any]], None] | None = None,
    on_epoch: Callable[[int], None] | None = None,
    tables: dict[Path, FrameTable] | None = None,
) -> list[dict[str, Any]]:
    """Run ``jobs`` (``workers`` processes; 1 runs them here, in order); summaries in job order.

    Jobs of the same phase are independent, so the order of execution does not change any
    result: every job seeds itself. ``on_epoch(n)`` reports ``n`` finished epochs (for a
    progress bar); ``tables`` maps a job's ``data_root`` to an in-memory table (no reading).
    """
    tables = tables or {}
    results: list[dict[str, Any] | None] = [None] * len(jobs)
    if workers <= 1 or len(jobs) <= 1:
        ticks = _CallbackQueue(on_epoch) if on_epoch else None
        for index, job in enumerate(jobs):
            results[index] = run_job(job, tables.get(Path(job.data_root)), ticks)
            if on_done:
                on_done(job, results[index])  # type: ignore[arg-type]
        return results  # type: ignore[return-value]
    context = multiprocessing.get_context("spawn")
    order = longest_first(jobs, tables)
    with (
        context.Manager() as manager,
        futures.ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool,
    ):
        queue = manager.Queue()
        pending = {
            pool.submit(run_job, jobs[i], tables.get(Path(jobs[i].data_root)), queue): i for i in order
        }
        while pending:
            done, _ = futures.wait(pending, timeout=0.5, return_when=futures.FIRST_COMPLETED)
            _drain(queue, on_epoch)
            for finished in done:
                index = pending.pop(finished)
                results[index] = finished.result()
                if on_done:
                    on_done(jobs[index], results[index])  # type: ignore[arg-type]
        _drain(queue, on_epoch)
    return results  # type: ignore[return-value]


STEP_SECONDS = {"BCModel": 0.6e-3, "BojarskiModel": 1.4e-3, "PfeifferModel": 1.1e-3}
"""Wall seconds of one batch-9 training step per model class, as measured in a two-worker pool
on a 2-core machine (``python -m bcnav_pipeline.benchmarks.train --part phases``). Only their
ratios matter: they order the jobs."""

_DEFAULT_STEP_SECONDS = 1e-3


def job_rows(job: TrainJob, table: FrameTable | None = None) -> int:
    """Training rows per epoch of ``job``: the table's length, else the dataset's
    ``meta/info.json`` ``total_frames``; less the validation share, capped per epoch."""
    if table is not None:
        rows = len(table)
    else:
        try:
            info = json.loads((Path(job.data_root) / "meta" / "info.json").read_text())
            rows = int(info["total_frames"])
        except (OSError, ValueError, KeyError, TypeError):
            rows = 0
    rows = int(rows * (1.0 - job.validation_fraction))
    cap = job.settings.max_samples_per_epoch
    return min(rows, cap) if cap is not None else rows


def estimated_seconds(job: TrainJob, table: FrameTable | None = None) -> float:
    """Rough CPU time of ``job``: epochs x steps per epoch x the model's step cost."""
    model = get_method(job.method).model.rpartition(":")[2]
    steps = -(-job_rows(job, table) // max(1, job.settings.batch_size))
    return job.settings.epochs * steps * STEP_SECONDS.get(model, _DEFAULT_STEP_SECONDS)


def longest_first(jobs: list[TrainJob], tables: dict[Path, FrameTable] | None = None) -> list[int]:
    """Job indices by decreasing :func:`estimated_seconds` (ties: job order): submitted in this
    order to a pool, the longest-processing-time-first rule lets the workers finish together."""
    tables = tables or {}
    costs = [estimated_seconds(job, tables.get(Path(job.data_root))) for job in jobs]
    return sorted(range(len(jobs)), key=lambda i: -costs[i])


class _CallbackQueue:
    """A stand-in for a queue in the single-process case: ``put`` calls the callback."""

    def __init__(self, callback: Callable[[int], None]) -> None:
        self.callback = callback

    def put(self, amount: int) -> None:
        self.callback(amount)


def _drain(queue: Any, on_epoch: Callable[[int], None] | None) -> None:
    count = 0
    while not queue.empty():
        count += queue.get_nowait()
    if count and on_epoch:
        on_epoch(count)


def phase_settings(phase: Any, method: str, seed: int) -> LoopSettings:
    """Loop settings of a ``config.TrainPhaseParams`` for ``method`` (the control-frame cap
    applies to control-rate methods only)."""
    control = get_method(method).data_rate == "control"
    return LoopSettings(
        epochs=phase.epochs,
        batch_size=phase.batch_size,
        learning_rate=phase.learning_rate,
        seed=seed,
        max_samples_per_epoch=phase.max_control_frames_per_epoch if control else None,
    )
