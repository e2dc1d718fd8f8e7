"""The two training phases as job lists (what stages ``pretrain`` and ``finetune`` run).

Pure planning: params in, :class:`TrainJob` list out; where inputs and outputs really live is
decided by the caller's ``resolve_input`` / ``resolve_output`` (a stage passes
``ctx.input_path`` / ``ctx.output_path``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from pathlib import Path
from typing import Any

from bcnav_pipeline.policies import get_method
from bcnav_pipeline.training.layout import (
    FINETUNE,
    PRETRAIN,
    pretrain_methods,
    run_dir,
    training_dataset,
)
from bcnav_pipeline.training.loop import LoopSettings

PHASES = (PRETRAIN, FINETUNE)
SOURCE = {PRETRAIN: "planner", FINETUNE: "human"}


@dataclasses.dataclass(frozen=True)
class TrainJob:
    """One training run (picklable: it is what a worker process receives).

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


def phase_methods(params: Any, phase: str) -> list[str]:
    """Methods trained in ``phase``: pretrain the pretrained ones, finetune all listed."""
    if phase not in PHASES:
        raise ValueError(f"unknown phase {phase!r}; expected one of {PHASES}")
    methods = list(params.train.methods)
    return pretrain_methods(methods) if phase == PRETRAIN else methods


def phase_outputs(params: Any, phase: str) -> list[str]:
    return [
        run_dir(phase, suite, method, seed)
        for suite in params.suites
        for method in phase_methods(params, phase)
        for seed in params.train.seeds
    ]


def phase_inputs(params: Any, phase: str) -> list[str]:
    paths: list[str] = []
    for suite in params.suites:
        for method in phase_methods(params, phase):
            data = training_dataset(suite, SOURCE[phase], method)
            if data not in paths:
                paths.append(data)
            spec = get_method(method)
            if phase == FINETUNE and spec.pretrained and spec.init_from:
                paths += [run_dir(PRETRAIN, suite, spec.init_from, k) for k in params.train.seeds]
    return paths


def plan_jobs(
    params: Any,
    phase: str,
    resolve_input: Callable[[str], Path],
    resolve_output: Callable[[str], Path],
) -> list[TrainJob]:
    """One job per (suite, method, seed) of ``phase``."""
    phase_params = getattr(params.train, phase)
    jobs = []
    for suite in params.suites:
        for method in phase_methods(params, phase):
            spec = get_method(method)
            for seed in params.train.seeds:
                init = None
                if phase == FINETUNE and spec.pretrained and spec.init_from:
                    init = resolve_input(run_dir(PRETRAIN, suite, spec.init_from, seed))
                jobs.append(
                    TrainJob(
                        method=method,
                        suite=suite,
                        seed=seed,
                        data_root=resolve_input(training_dataset(suite, SOURCE[phase], method)),
                        out_dir=resolve_output(run_dir(phase, suite, method, seed)),
                        settings=phase_settings(phase_params, method, seed),
                        config=None if init else spec.config_cls().from_params(params).to_dict(),
                        init_checkpoint=init,
                        validation_fraction=phase_params.validation_fraction,
                        checkpoint_every=params.train.checkpoint_every_epochs,
                        num_threads=params.train.num_threads,
                    )
                )
    return jobs
