"""The two training phases as job lists (what stages ``pretrain`` and ``finetune`` run).

Pure planning: params in, :class:`~bcnav_pipeline.training.jobs.TrainJob` list out; where
inputs and outputs really live is decided by the caller's ``resolve_input`` / ``resolve_output``
(a stage passes ``ctx.input_path`` / ``ctx.output_path``).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from bcnav_pipeline.policies import get_method
from bcnav_pipeline.policies.registry import _resolve
from bcnav_pipeline.training.jobs import TrainJob, phase_settings
from bcnav_pipeline.training.layout import (
    FINETUNE,
    PRETRAIN,
    pretrain_methods,
    run_dir,
    training_dataset,
)

PHASES = (PRETRAIN, FINETUNE)
SOURCE = {PRETRAIN: "planner", FINETUNE: "human"}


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
            config_cls = _resolve(spec.config)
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
                        config=None if init else config_cls.from_params(params).to_dict(),
                        init_checkpoint=init,
                        validation_fraction=phase_params.validation_fraction,
                        checkpoint_every=params.train.checkpoint_every_epochs,
                        num_threads=params.train.num_threads,
                    )
                )
    return jobs
