"""Training: one loop for every method, checkpoints, and the per-run runner.

Public API::

    from bcnav_pipeline.training import (
        FrameTable, table_from_frames, stack_within_episodes, split_by_episode,   # data.py
        LoopSettings, EpochRecord, fit, evaluate,                                  # loop.py
        save_checkpoint, load_checkpoint, load_weights_into, CheckpointError,      # checkpoint.py
        train_method, RunResult,                                                   # runner.py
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
from bcnav_pipeline.training.runner import RunResult, train_method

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
