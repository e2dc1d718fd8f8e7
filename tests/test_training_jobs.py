"""Jobs run in a process pool give the same weights as in-process, and report progress."""

from __future__ import annotations

import torch

from bcnav_pipeline.training import LoopSettings, load_checkpoint, table_from_frames
from bcnav_pipeline.training.jobs import TrainJob, run_jobs
from bcnav_pipeline.training.synthetic import control_episodes, decision_episodes


def test_pool_and_in_process_runs_agree(tmp_path):
    tables = {
        tmp_path / "d": table_from_frames(decision_episodes(2, 6)),
        tmp_path / "c": table_from_frames(control_episodes(2, 8)),
    }

    def jobs(out):
        return [
            TrainJob("bc", "simple", 0, tmp_path / "d", out / "bc", LoopSettings(epochs=2)),
            TrainJob("pfeiffer", "simple", 0, tmp_path / "c", out / "pf", LoopSettings(epochs=1)),
        ]

    ticks: list[int] = []
    here = run_jobs(jobs(tmp_path / "here"), workers=1, tables=tables, on_epoch=ticks.append)
    pool = run_jobs(jobs(tmp_path / "pool"), workers=2, tables=tables)
    assert sum(ticks) == 3
    assert [(r["method"], r["train_rows"]) for r in here] == [("bc", 12), ("pfeiffer", 16)]
    assert [r["method"] for r in pool] == ["bc", "pfeiffer"]
    for name in ("bc", "pf"):
        a = load_checkpoint(tmp_path / "here" / name).model.state_dict()
        b = load_checkpoint(tmp_path / "pool" / name).model.state_dict()
        assert all(torch.equal(a[k], b[k]) for k in a)
