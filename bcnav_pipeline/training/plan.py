"""The two training phases as units and job lists (what stages ``pretrain`` and ``finetune`` run).

Pure planning: params in, :class:`PhaseUnit` and :class:`TrainJob` lists out; where inputs and outputs really live is decided by the caller's ``resolve_input`` /
``resolve_output`` (a stage passes ``ctx.input_path`` / ``ctx.output_path``).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from bcnav_pipeline.policies import get_method
from bcnav_pipeline.training.layout import (
    FINETUNE,
    PRETRAIN,
    phase_dir,
    pretrain_methods,
    run_dir,
    training_dataset,
)
from bcnav_pipeline.training.loop import LoopSettings

PHASES = (PRETRAIN, FINETUNE)
SOURCE = {PRETRAIN: "planner", FINETUNE: "human"}
#: Params keys that only say which units a phase has (suites, methods, seeds): none of them is
#: part of one unit's result, whose own suite, method and seed are in its key.
UNIT_ENUMERATING_KEYS = ("suites", "train.methods", "train.seeds")


@dataclasses.dataclass(frozen=True)
class PhaseUnit:
    """One training run of a phase: project-relative inputs it reads and the folder it writes."""

    suite: str
    method: str
    seed: int
    inputs: tuple[str, ...]
    output: str

    @property
    def key(self) -> str:
        return f"{self.suite}/{self.method}/seed-{self.seed}"

    @property
    def init_checkpoint(self) -> str | None:
        """The pretrain checkpoint a fine-tuning run starts from, if any."""
        return self.inputs[1] if len(self.inputs) > 1 else None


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
        init_label: how the saved config names ``init_checkpoint`` (its project-relative path).
        validation_fraction: share of episodes held out.
        checkpoint_every: save a resumable checkpoint every this many epochs.
        num_threads: torch intra-op threads in the process running the job.
        mirror: train on the rows and their left-right mirror images (the phase's ``mirror``).
    """

    method: str
    suite: str
    seed: int
    data_root: Path
    out_dir: Path
    settings: LoopSettings
    config: dict[str, Any] | None = None
    init_checkpoint: Path | None = None
    init_label: str | None = None
    validation_fraction: float = 0.0
    checkpoint_every: int = 10
    num_threads: int = 1
    mirror: bool = False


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
    return [phase_dir(phase, suite) for suite in params.suites]


def phase_inputs(params: Any, phase: str) -> list[str]:
    paths: list[str] = []
    for suite in params.suites:
        for method in phase_methods(params, phase):
            data = training_dataset(suite, SOURCE[phase], method)
            if data not in paths:
                paths.append(data)
            spec = get_method(method)
            if phase == FINETUNE and spec.pretrained and spec.init_from:
                if phase_dir(PRETRAIN, suite) not in paths:
                    paths.append(phase_dir(PRETRAIN, suite))
    return paths


def phase_units(params: Any, phase: str) -> list[PhaseUnit]:
    """One unit per (suite, method, seed) of ``phase``: its training data (then, fine-tuning a
    pretrained method, the pretrain checkpoint of the same seed) and its run folder."""
    units = []
    for suite in params.suites:
        for method in phase_methods(params, phase):
            spec = get_method(method)
            data = training_dataset(suite, SOURCE[phase], method)
            for seed in params.train.seeds:
                inputs = [data]
                if phase == FINETUNE and spec.pretrained and spec.init_from:
                    inputs.append(run_dir(PRETRAIN, suite, spec.init_from, seed))
                units.append(PhaseUnit(suite, method, seed, tuple(inputs), run_dir(phase, suite, method, seed)))
    return units


def plan_jobs(
    params: Any,
    phase: str,
    resolve_input: Callable[[str], Path],
    resolve_output: Callable[[str], Path],
    units: Sequence[PhaseUnit] | None = None,
) -> list[TrainJob]:
    """One job per unit of ``phase`` (default: every unit, :func:`phase_units`)."""
    phase_params = getattr(params.train, phase)
    jobs = []
    for unit in phase_units(params, phase) if units is None else units:
        spec = get_method(unit.method)
        init = unit.init_checkpoint
        jobs.append(
            TrainJob(
                method=unit.method,
                suite=unit.suite,
                seed=unit.seed,
                data_root=resolve_input(unit.inputs[0]),
                out_dir=resolve_output(unit.output),
                settings=phase_settings(phase_params, unit.method, unit.seed),
                config=None if init else spec.config_cls().from_params(params).to_dict(),
                init_checkpoint=resolve_input(init) if init else None,
                init_label=init,
                validation_fraction=phase_params.validation_fraction,
                checkpoint_every=params.train.checkpoint_every_epochs,
                num_threads=params.train.num_threads,
                mirror=phase_params.mirror,
            )
        )
    return jobs
