"""The fan-out module: job order whatever the executor, longest first, errors as raised,
progress from inside jobs, stored results reused, one world cache per process."""

from __future__ import annotations

import functools
import pickle
import sys

import pytest
from parallel_jobs import CorruptInput, fail_on, square_after_ticks

from bcnav_pipeline.config import Params
from bcnav_pipeline.parallel import (
    ExecutorError,
    JobRunner,
    ResultStore,
    cached_nav_stack,
    cached_simulation,
    longest_first,
    map_resumable,
    release_worlds,
    run_jobs,
    world_runtime,
)


@pytest.mark.parametrize("workers", [1, 2])
def test_job_order_progress_errors_and_a_kept_pool(workers: int) -> None:
    jobs = [3, 1, 4, 1, 5]
    ticks: list[int] = []
    finished: list[int] = []
    with JobRunner("process", workers) as runner:
        results = runner.map(square_after_ticks, jobs, costs=[0, 0, 1, 0, 2],
                             on_done=lambda index, _: finished.append(index),
                             on_progress=ticks.append)
        assert results == [9, 1, 16, 1, 25]
        assert sum(ticks) == sum(jobs) and sorted(finished) == [0, 1, 2, 3, 4]
        with pytest.raises(CorruptInput, match=r"^job 2: corrupt input$"):
            runner.map(functools.partial(fail_on, 2), [0, 1, 2, 3])
        assert list(runner.imap(square_after_ticks, [2, 0, 1])) == [4, 0, 1]
        assert runner.map(square_after_ticks, []) == []


def test_longest_first_keeps_job_order_among_equals() -> None:
    assert longest_first([1.0, 3.0, 1.0, 3.0, 0.0]) == [1, 3, 0, 2, 4]
    assert longest_first([]) == []


def test_unknown_executor_and_bad_costs_are_errors() -> None:
    with pytest.raises(ExecutorError, match="unknown executor 'slurm'"):
        JobRunner("slurm")
    with pytest.raises(ValueError, match="2 costs for 3 jobs"):
        run_jobs(square_after_ticks, [1, 2, 3], costs=[1.0, 2.0])


def test_stored_results_are_reused_and_others_saved(tmp_path) -> None:
    store = ResultStore(tmp_path / "scratch")
    store.save(1, "job-b", "stored b")
    store.save(2, "another plan", "stale")
    (tmp_path / "scratch" / "job-000003.pkl").write_bytes(b"truncated")
    calls: list[str] = []

    def run(job: str) -> str:
        calls.append(job)
        return f"ran {job}"

    keys = ["job-a", "job-b", "job-c", "job-d"]
    seen: list[int] = []
    with JobRunner() as runner:
        results, reused = map_resumable(runner, run, keys, store, key=str,
                                        on_done=lambda index, _: seen.append(index))
    assert results == ["ran job-a", "stored b", "ran job-c", "ran job-d"]
    assert reused == 1 and calls == ["job-a", "job-c", "job-d"] and sorted(seen) == [0, 1, 2, 3]
    assert store.load(3, "job-d") == (True, "ran job-d")
    assert store.load(3, "job-x") == (False, None)
    with (tmp_path / "scratch" / "job-000000.pkl").open("rb") as handle:
        assert pickle.load(handle) == {"key": "job-a", "result": "ran job-a"}
    assert not list((tmp_path / "scratch").glob(".*.tmp"))


def test_one_world_cache_per_process() -> None:
    params = Params()
    release_worlds()
    try:
        sim, stack = world_runtime("simple_train", params.sim, params.nav)
        assert cached_simulation("simple_train", params.sim) is sim
        assert cached_nav_stack("simple_train", params.nav, params.sim) is stack
        other_nav = params.nav.model_copy(deep=True)
        other_nav.costmap.inflation_radius_m = 0.8
        assert cached_nav_stack("simple_train", other_nav, params.sim) is not stack
        other = params.model_copy(deep=True)
        other.sim.lidar.max_range_m = 5.0
        assert cached_simulation("simple_train", other.sim) is not sim
        assert sim.world.name == "simple_train" and stack.world.name == "simple_train"
    finally:
        release_worlds()
    assert cached_simulation("simple_train", params.sim) is not sim
    release_worlds()


def test_ray_missing_is_a_clear_error(monkeypatch) -> None:
    monkeypatch.setitem(sys.modules, "ray", None)
    with pytest.raises(ExecutorError, match=r"parallel.executor is 'ray' but ray is not installed"):
        run_jobs(square_after_ticks, [1], executor="ray")
    assert run_jobs(square_after_ticks, [], executor="ray") == []
