"""How long a training job roughly takes: the cost a pool uses to submit the longest first.

Only the ratios between jobs matter (they order the submissions); no result depends on them.
"""

from __future__ import annotations

import json
from pathlib import Path

from bcnav_pipeline.policies import get_method
from bcnav_pipeline.training.data import FrameTable
from bcnav_pipeline.training.plan import TrainJob

STEP_SECONDS = {"BCModel": 0.7e-3, "BojarskiModel": 2.7e-3, "PfeifferModel": 1.5e-3}
"""Relative CPU seconds of one batch-9 training step per model class, as the loop runs it (bc's
hand step, the baselines through autograd); ``bcnav bench train --part hand-step`` measures
them."""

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
