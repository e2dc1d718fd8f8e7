"""Training: one loop for every method, checkpoints, one run, and a phase of runs.

Modules: ``data`` (frame tables), ``loop`` (epochs and steps), ``checkpoint`` (folders),
``run_one`` (one run into one folder, resumable; the work unit), ``plan`` (a phase's jobs from
params), ``job_cost`` (rough job durations, longest first), ``run_phase`` (a stage fans a
phase's jobs out with :mod:`bcnav_pipeline.parallel`), ``layout`` (where runs live).

Public API::

    from bcnav_pipeline.training import (
        FrameTable, table_from_frames, stack_within_episodes, split_by_episode,   # data.py
        LoopSettings, EpochRecord, fit, evaluate,                                  # loop.py
        save_checkpoint, load_checkpoint, load_weights_into, CheckpointError,      # checkpoint.py
        train_method, RunResult,                                                   # run_one.py
    )
"""

from bcnav_pipeline.training.checkpoint import (
    CheckpointError,
    load_checkpoint,
    load_weights_into,
    save_checkpoint,
)
from bcnav_pipeline.training.data import (
    FrameTable,
    TrainingDataError,
    add_control_stacks,
    split_by_episode,
    stack_within_episodes,
    table_from_frames,
)
from bcnav_pipeline.training.loop import EpochRecord, LoopSettings, evaluate, fit
from bcnav_pipeline.training.run_one import RunResult, train_method

__all__ = [
    "CheckpointError",
    "EpochRecord",
    "FrameTable",
    "LoopSettings",
    "RunResult",
    "TrainingDataError",
    "add_control_stacks",
    "evaluate",
    "fit",
    "load_checkpoint",
    "load_weights_into",
    "save_checkpoint",
    "split_by_episode",
    "stack_within_episodes",
    "table_from_frames",
    "train_method",
]
