"""Evaluation jobs on a local Ray instance give the same trials as in-process (Ray is an
optional extra: skipped when it is not installed)."""

from __future__ import annotations

import pytest

ray = pytest.importorskip("ray", reason="ray is an optional extra (pip install 'ray[default]')")

import pandas as pd

from bcnav_pipeline.config import Params
from bcnav_pipeline.evaluation.jobs import EvalJob, run_jobs
from bcnav_pipeline.evaluation.trials import trials_frame


def test_ray_matches_in_process() -> None:
    params = Params.model_validate({"evaluate": {"max_decisions": 4}}).model_dump(mode="json")
    jobs = [EvalJob(suite="simple", world_role=role, world=world, task_id="eval_1",
                    method="planner", seed=0, trials=(0, 1), checkpoint=None,
                    reference_xy=None, params=params)
            for role, world in (("train", "simple_train"), ("test", "simple_test"))]
    local = run_jobs(jobs, workers=1)
    remote = run_jobs(jobs, executor="ray", ray_address=None)
    frame = lambda results: trials_frame([r.record for rs in results for r in rs])
    assert len(frame(local)) == 4
    pd.testing.assert_frame_equal(frame(remote), frame(local))
