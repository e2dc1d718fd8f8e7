"""Claims checked seed by seed (bcnav_pipeline.evaluation.claims)."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from bcnav_pipeline.evaluation.claims import check_claims


def _seeds(rows):
    base = {"suite": "s", "world_role": "test", "world": "w", "n_trials": 10, "inv_mhd": 1.0,
            "other_clearance_m": 0.8, "same_side_share": 1.0, "success": 1.0,
            "target_clearance_m": 1.0}
    return pd.DataFrame([{**base, **r} for r in rows])


def _claim(table, key):
    row = table[table["claim"] == key]
    return None if row.empty else (int(row.iloc[0]["holds"]), int(row.iloc[0]["n_seeds"]))


def test_trained_rows_pair_by_seed_and_single_runs_compare_with_every_seed() -> None:
    table = check_claims(_seeds([
        {"method": "bc", "seed": 0, "target_clearance_m": 1.6},
        {"method": "bc", "seed": 1, "target_clearance_m": 1.0},
        {"method": "bc", "seed": 2, "target_clearance_m": 1.3},
        {"method": "bc_pretrain_only", "seed": 0, "target_clearance_m": 0.7},
        {"method": "bc_pretrain_only", "seed": 1, "target_clearance_m": 1.2},  # beats seed 1
        {"method": "bc_pretrain_only", "seed": 2, "target_clearance_m": 0.7},
        {"method": "planner", "seed": 0, "target_clearance_m": 1.1},
        {"method": "human", "seed": 0, "target_clearance_m": 2.0},
    ]))
    assert _claim(table, "berth_vs_pretrain") == (2, 3)
    assert _claim(table, "berth_vs_planner") == (2, 3)      # 1.6 and 1.3 beat the planner's 1.1
    assert _claim(table, "berth_vs_human") == (1, 3)        # only 1.6 >= 0.75 * 2.0
    assert _claim(table, "mhd_vs_bojarski") is None          # no bojarski rows: left out


def test_undefined_values_and_the_success_floor() -> None:
    table = check_claims(_seeds([
        {"method": "bc", "seed": 0, "success": 0.95, "inv_mhd": math.nan},
        {"method": "bc", "seed": 1, "success": 0.85, "inv_mhd": 2.0},
        {"method": "bojarski", "seed": 0, "success": 0.1, "inv_mhd": 0.5},
        {"method": "bojarski", "seed": 1, "success": 0.9, "inv_mhd": 0.5},
    ]))
    assert _claim(table, "success_floor") == (1, 2)
    assert _claim(table, "success_vs_bojarski") == (1, 2)   # seed 1: 0.85 < 0.9
    assert _claim(table, "mhd_vs_bojarski") == (1, 2)       # seed 0 has no successful trial
    row = table[table["claim"] == "success_floor"].iloc[0]
    assert row["bc_mean"] == pytest.approx(0.9) and row["compared_mean"] == 0.9
