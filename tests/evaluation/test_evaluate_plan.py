"""Planning evaluation jobs: every (world, task, method, seed) covered, trials chunked, keys
unique, end-to-end baselines submitted first."""

from __future__ import annotations

import numpy as np

from bcnav_pipeline.config import Params
from bcnav_pipeline.evaluation.plan import EvalJob, job_costs, plan_jobs
from bcnav_pipeline.parallel import longest_first


def test_plan_jobs_chunks_trials_and_covers_every_combination() -> None:
    params = Params.model_validate({
        "suites": {"simple": {"train_world": "simple_train", "test_world": "simple_test"}},
        "train": {"methods": ["bc"], "seeds": [0, 1]},
        "evaluate": {"methods": ["bc", "planner", "bc_masked", "bojarski"],
                     "trials_per_task": 25},
    })
    jobs = plan_jobs(params, {}, lambda rel: "/abs/" + rel, trials_per_job=10)
    # bojarski is not trained -> left out; planner runs under the first seed only
    assert {j.method for j in jobs} == {"bc", "planner", "bc_masked"}
    assert {j.seed for j in jobs if j.method == "planner"} == {0}
    assert [j.trials for j in jobs[:3]] == [tuple(range(10)), tuple(range(10, 20)),
                                            tuple(range(20, 25))]
    per = {}
    for j in jobs:
        per.setdefault((j.world, j.task_id, j.method, j.seed), []).extend(j.trials)
    assert len(per) == 6 * (2 + 1 + 2)  # tasks x (bc seeds + planner + bc_masked seeds)
    assert all(sorted(v) == list(range(25)) for v in per.values())
    bc_masked = next(j for j in jobs if j.method == "bc_masked" and j.seed == 1)
    assert bc_masked.checkpoint == "/abs/stages/finetune/simple/bc/seed-1"


def test_end_to_end_jobs_go_first_and_the_rest_keep_plan_order() -> None:
    methods = ["bc", "pfeiffer", "planner", "bojarski", "bc", "pfeiffer"]
    jobs = [EvalJob(suite="s", world_role="train", world="w", task_id="t", method=m, seed=0,
                    trials=(k,), checkpoint=None, reference_xy=None)
            for k, m in enumerate(methods)]
    assert longest_first(job_costs(jobs)) == [1, 3, 5, 0, 2, 4]


def test_every_job_of_a_plan_has_its_own_key() -> None:
    params = Params.model_validate({
        "suites": {"simple": {"train_world": "simple_train", "test_world": "simple_test"}},
        "train": {"methods": ["bc"], "seeds": [0, 1]},
        "evaluate": {"methods": ["bc", "planner", "bc_masked"], "trials_per_task": 25},
    })
    jobs = plan_jobs(params, {}, lambda rel: "/abs/" + rel, trials_per_job=10)
    assert len({job.key for job in jobs}) == len(jobs)
    assert jobs[1].key == "simple/simple_train/eval_1/bc/seed-0/trials-10-19"


def test_the_human_route_runs_once_on_the_tasks_with_held_out_demos() -> None:
    params = Params.model_validate({
        "suites": {"simple": {"train_world": "simple_train", "test_world": "simple_test"}},
        "train": {"methods": ["bc"], "seeds": [0, 1]},
        "evaluate": {"methods": ["bc", "human_route"], "trials_per_task": 10},
    })
    route = np.array([[0.0, 0.0], [1.0, 0.0]])
    jobs = plan_jobs(params, {("simple_train", "eval_1"): route}, lambda rel: "/abs/" + rel)
    routes = [j for j in jobs if j.method == "human_route"]
    assert [(j.world, j.task_id, j.seed, j.checkpoint) for j in routes] == [
        ("simple_train", "eval_1", 0, None)]
    assert np.array_equal(np.asarray(routes[0].reference_xy), route)
    assert len([j for j in jobs if j.method == "bc"]) == 6 * 2
