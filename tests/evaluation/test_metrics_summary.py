"""summarize_trials / seed_table / per_task_table on a hand-built trials table (exact values)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from bcnav_pipeline.evaluation.summary import per_task_table, seed_table, summarize_trials
from bcnav_pipeline.evaluation.trials import TrialRecord, trials_frame


def _rec(method, success, inv, *, world="w_test", role="test", task="t1", seed=0, trial=0,
         collided=False, target=1.0, other=0.8, passed=1, same=1):
    return TrialRecord(suite="s", world=world, world_role=role, task_id=task, method=method,
                       seed=seed, trial=trial, success=success, collided=collided,
                       timed_out=not success and not collided, decision_steps=5,
                       path_length_m=10.0, time_s=20.0, min_target_clearance_m=target,
                       min_other_clearance_m=other, targets_passed=passed,
                       targets_same_side=same, inv_mhd=inv if success else math.nan,
                       traj_x_m=[0.0, 1.0], traj_y_m=[0.0, 0.0])


@pytest.fixture()
def table():
    recs = []
    bc = [(True, 2.0, 1.6), (True, 3.0, 1.8), (True, 4.0, 2.0), (False, 0, 0.1)]
    boj = [(True, 1.0, 0.5), (False, 0, 0.5), (False, 0, 0.5), (False, 0, 0.5)]
    pfe = [(True, 1.5, 0.7), (True, 2.5, 0.6), (False, 0, 0.6), (True, 2.0, 0.8)]
    planner = [(True, 1.0, 0.6), (True, 1.2, 0.6), (True, 1.1, 0.7), (True, 0.9, 0.6)]
    for method, outcomes in (("bc", bc), ("bojarski", boj), ("pfeiffer", pfe),
                             ("planner", planner)):
        for k, (ok, inv, target) in enumerate(outcomes):
            recs.append(_rec(method, ok, inv, trial=k, task=f"t{k % 2}", target=target,
                             same=int(method == "bc"),
                             collided=(method == "bojarski" and k == 1)))
    recs.append(_rec("bc", True, 5.0, world="w_train", role="train"))
    recs.append(_rec("bc", True, 6.0, world="w_train", role="train", trial=1))
    return trials_frame(recs)


def test_method_rows(table) -> None:
    s = summarize_trials(table, bootstrap_samples=100)
    m = s.methods
    assert list(m["world"].unique()) == ["w_train", "w_test"]  # train world first
    bc = m[(m["world"] == "w_test") & (m["method"] == "bc")].iloc[0]
    assert (bc["n_trials"], bc["n_success"], bc["success_rate"]) == (4, 3, 0.75)
    assert bc["success_se"] == pytest.approx(np.std([1, 1, 1, 0], ddof=1) / 2)
    assert bc["inv_mhd_mean"] == pytest.approx(3.0)
    assert bc["inv_mhd_se"] == pytest.approx(1.0 / math.sqrt(3))
    # clearances over the successful trials only: 1.6, 1.8, 2.0 (the failure's 0.1 is left out)
    assert bc["target_clearance_median_m"] == pytest.approx(1.8)
    assert (bc["target_clearance_q25_m"], bc["target_clearance_q75_m"]) == pytest.approx((1.7, 1.9))
    assert bc["same_side_share"] == 1.0
    boj = m[(m["world"] == "w_test") & (m["method"] == "bojarski")].iloc[0]
    assert boj["collision_rate"] == 0.25 and boj["timeout_rate"] == 0.5
    assert math.isnan(boj["inv_mhd_se"])  # one successful trial
    assert boj["same_side_share"] == 0.0
    assert bc["n_seeds"] == 1 and bc["success_seed_mean"] == bc["success_seed_ci_low"] == 0.75


def test_seed_values_and_bootstrap_over_seeds() -> None:
    recs = [_rec("bc", True, 1.0 + s, seed=s, trial=k, target=1.0 + 0.5 * s + 0.1 * k)
            for s in range(3) for k in range(3)]
    recs.append(_rec("bc", False, 0.0, seed=2, trial=3, target=0.0))
    seeds = seed_table(trials_frame(recs))
    assert list(seeds["seed"]) == [0, 1, 2]
    assert list(seeds["success"]) == [1.0, 1.0, 0.75]
    assert list(seeds["inv_mhd"]) == pytest.approx([1.0, 2.0, 3.0])
    assert list(seeds["target_clearance_m"]) == pytest.approx([1.1, 1.6, 2.1])
    row = summarize_trials(trials_frame(recs), bootstrap_samples=500).methods.iloc[0]
    assert row["n_seeds"] == 3
    assert row["target_clearance_m_seed_mean"] == pytest.approx(1.6)
    assert 1.1 <= row["target_clearance_m_seed_ci_low"] < 1.6 < row["target_clearance_m_seed_ci_high"] <= 2.1


def test_comparisons_families_directions_and_p_values(table) -> None:
    c = summarize_trials(table).comparisons
    test_world = c[c["world"] == "w_test"]
    base = test_world[test_world["family"] == "baselines"]
    assert sorted(base["other"]) == ["bojarski", "bojarski", "pfeiffer", "pfeiffer"]
    assert (base["alpha_corrected"] == 0.025).all()
    row = base[(base["other"] == "pfeiffer") & (base["metric"] == "inv_mhd")].iloc[0]
    ref = stats.ttest_ind([2.0, 3.0, 4.0], [1.5, 2.5, 2.0], equal_var=False)
    assert row["p_value"] == pytest.approx(ref.pvalue)
    assert (row["n_reference"], row["n_other"], row["direction"]) == (3, 3, 1)
    berth = test_world[test_world["family"] == "clearance"]
    assert list(berth["other"]) == ["planner"] and list(berth["metric"]) == ["target_clearance"]
    assert berth.iloc[0]["direction"] == 1 and berth.iloc[0]["alpha_corrected"] == 0.05
    extra = test_world[test_world["family"] == "extra"]
    assert list(extra["other"].unique()) == ["planner"] and (extra["alpha_corrected"] == 0.05).all()
    # the planner succeeds more often than bc: direction -1, whatever the significance
    assert extra[extra["metric"] == "success"].iloc[0]["direction"] == -1
    assert c[c["world"] == "w_train"].empty  # bc alone: nothing to compare


def test_per_task_table(table) -> None:
    t = per_task_table(table[table["world"] == "w_test"])
    bc_t0 = t[(t["method"] == "bc") & (t["task_id"] == "t0")].iloc[0]
    assert (bc_t0["n_trials"], bc_t0["success_rate"], bc_t0["inv_mhd_mean"]) == (2, 1.0, 3.0)
    assert bc_t0["target_clearance_median_m"] == pytest.approx(1.8)
    bc_t1 = t[(t["method"] == "bc") & (t["task_id"] == "t1")].iloc[0]
    assert bc_t1["success_rate"] == 0.5 and bc_t1["inv_mhd_mean"] == 3.0


def test_validate_trials_errors(table) -> None:
    from bcnav_pipeline.evaluation.trials import validate_trials

    with pytest.raises(ValueError, match=r"x\.parquet: missing columns \['seed'\]"):
        validate_trials(table.drop(columns=["seed"]), source="x.parquet")
    bad = table.copy()
    bad.loc[0, "world_role"] = "eval"
    with pytest.raises(ValueError, match="world_role must be one of"):
        validate_trials(bad)


def test_the_human_route_reference_is_never_tested(table) -> None:
    import pandas as pd

    route = trials_frame([_rec("human_route", True, 9.0, trial=k, target=1.9) for k in range(4)])
    with_route = summarize_trials(pd.concat([table, route], ignore_index=True))
    assert "human_route" not in set(with_route.comparisons["other"])
    pd.testing.assert_frame_equal(with_route.comparisons, summarize_trials(table).comparisons)
    assert "human_route" in set(with_route.methods["method"])
