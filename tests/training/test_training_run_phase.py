"""Training jobs fanned out: a process pool gives the same weights as this process, progress
comes per epoch, and the longest jobs are submitted first."""

from __future__ import annotations

import pytest
import torch

from bcnav_pipeline.benchmarks.synthetic_data import control_episodes, decision_episodes
from bcnav_pipeline.parallel import longest_first, run_jobs
from bcnav_pipeline.training import LoopSettings, load_checkpoint, table_from_frames
from bcnav_pipeline.training.job_cost import STEP_SECONDS, estimated_seconds, job_rows
from bcnav_pipeline.training.plan import TrainJob
from bcnav_pipeline.training.run_one import run_job_on_table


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

    def pairs(out):
        return [(job, tables[job.data_root]) for job in jobs(out)]

    ticks: list[int] = []
    pool_ticks: list[int] = []
    here = run_jobs(run_job_on_table, pairs(tmp_path / "here"), workers=1, on_progress=ticks.append)
    pool = run_jobs(run_job_on_table, pairs(tmp_path / "pool"), workers=2, costs=[1.0, 2.0],
                    on_progress=pool_ticks.append)
    assert sum(ticks) == 3 and sum(pool_ticks) == 3
    assert [(r["method"], r["train_rows"]) for r in here] == [("bc", 12), ("pfeiffer", 16)]
    assert [r["method"] for r in pool] == ["bc", "pfeiffer"]
    for name in ("bc", "pf"):
        a = load_checkpoint(tmp_path / "here" / name).model.state_dict()
        b = load_checkpoint(tmp_path / "pool" / name).model.state_dict()
        assert all(torch.equal(a[k], b[k]) for k in a)


def test_longest_jobs_go_first(tmp_path):
    meta = tmp_path / "urban_train" / "meta"
    meta.mkdir(parents=True)
    (meta / "info.json").write_text('{"total_frames": 7467}')
    tables = {tmp_path / "simple_train": table_from_frames(decision_episodes(2, 6))}
    capped = LoopSettings(epochs=90, max_samples_per_epoch=3000)
    jobs = [
        TrainJob("bc", "simple", 0, tmp_path / "simple_train", tmp_path / "a", LoopSettings(epochs=90)),
        TrainJob("pfeiffer", "urban", 0, tmp_path / "missing", tmp_path / "b", capped),
        TrainJob("bc", "urban", 0, tmp_path / "urban_train", tmp_path / "c", LoopSettings(epochs=90)),
        TrainJob("bc", "urban", 0, tmp_path / "urban_train", tmp_path / "d", capped, validation_fraction=0.5),
    ]
    assert [job_rows(j, tables.get(j.data_root)) for j in jobs] == [12, 0, 7467, 3000]
    # 90 epochs x ceil(7467 / 9) = 830 steps x the BC step cost
    assert estimated_seconds(jobs[2]) == pytest.approx(90 * 830 * STEP_SECONDS["BCModel"])
    assert longest_first([estimated_seconds(j, tables.get(j.data_root)) for j in jobs]) == [2, 3, 0, 1]
