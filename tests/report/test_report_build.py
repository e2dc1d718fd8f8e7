"""The report on a synthetic trials table: numbers, significance marks, self-containedness."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from eval_factories import synthetic_trials

from bcnav_pipeline.config import ReportParams
from bcnav_pipeline.evaluation import methods
from bcnav_pipeline.evaluation.metrics import welch_t_test
from bcnav_pipeline.report.build import ReportInputs, build_report
from bcnav_pipeline.report.figures import BC_HIGHER_MARK, BC_LOWER_MARK


@pytest.fixture(scope="module")
def built():
    trials, worlds, demos = synthetic_trials(trials_per_task=8, seeds=(0, 1))
    inputs = ReportInputs(
        trials=trials, worlds={n: w for n, w in worlds.values()}, human_demos=demos,
        protocol={"success_radius_m": 0.8, "max_decisions": 100, "decision_time_s": 4.0,
                  "baseline_time_budget_s": 400.0, "trials_per_task": 8,
                  "training_seeds": [0, 1]},
        provenance={"git_sha": "0123abc", "packages": {"numpy": np.__version__}},
        stage_runs={"evaluate": {"duration_s": 12.5, "git_sha": "0123abc", "seeds": {"e": 0}}},
        datasets=[{"suite": "synthetic", "dataset": "human_eval_raw", "episodes": 16,
                   "frames": 640, "fps": 10, "stage": "ingest_human_demos"}],
        params={"evaluate": {"trials_per_task": 8}},
    )
    return trials, demos, build_report(inputs, ReportParams(bootstrap_samples=200))


def test_metrics_match_trials(built) -> None:
    trials, _, art = built
    world = trials[(trials["world"] == "synthetic_test")]
    bc = world[world["method"] == methods.PROPOSED]
    boj = world[world["method"] == methods.BOJARSKI]
    rows = art.metrics["rows"]["synthetic"]["synthetic_test"]
    assert rows["bc"]["n_trials"] == len(bc) == 2 * 2 * 8
    assert rows["planner"]["n_trials"] == 2 * 8  # not trained: one run
    assert rows["bc"]["success_rate"] == pytest.approx(bc["success"].mean())
    ok = bc[bc["success"]]
    assert rows["bc"]["inv_mhd_mean"] == pytest.approx(ok["inv_mhd"].mean())
    assert rows["bc"]["target_clearance_median_m"] == pytest.approx(
        ok["min_target_clearance_m"].median())
    _, p = welch_t_test(bc["success"].astype(float), boj["success"].astype(float))
    test = art.metrics["tests"]["synthetic"]["synthetic_test"]["baselines"]["success"]["bojarski"]
    assert test["p_value"] == pytest.approx(p) and test["alpha"] == 0.025
    assert test["direction"] == (1 if bc["success"].mean() > boj["success"].mean() else -1)
    assert set(rows) == {*methods.ALL_METHODS, methods.HUMAN}
    headline = art.metrics["headline"]["synthetic"]["synthetic_test"]["bc"]
    per_seed = [bc[bc["seed"] == s]["success"].mean() for s in (0, 1)]
    assert headline["success"] == pytest.approx(np.mean(per_seed))


def test_human_reference_row_is_leave_one_out(built) -> None:
    _, demos, art = built
    human = art.metrics["rows"]["synthetic"]["synthetic_test"]["human"]
    n_demos = sum(len(d) for (w, _), d in demos.items() if w == "synthetic_test")
    assert human["n_trials"] == n_demos and human["success_rate"] == 1.0
    assert human["inv_mhd_mean"] is not None and math.isfinite(human["inv_mhd_mean"])
    assert "human" not in art.metrics["tests"]["synthetic"]["synthetic_test"]["extra"]["success"]


def test_claims_count_seeds(built) -> None:
    _, _, art = built
    claims = art.metrics["claims"]["synthetic"]["synthetic_test"]
    assert claims["success_vs_bojarski"]["n_seeds"] == 2
    assert 0 <= claims["berth_vs_pretrain"]["holds"] <= 2


def test_metrics_json_serialisable_without_nan(built) -> None:
    _, _, art = built
    text = json.dumps(art.metrics, allow_nan=False, sort_keys=True)
    assert "NaN" not in text


def test_fig4_marks_show_the_direction_of_each_significant_test(built) -> None:
    _, _, art = built
    comp = art.summary.comparisons
    for world in ("synthetic_train", "synthetic_test"):
        svg = art.figures[f"synthetic_{world}_fig4.svg"].decode()
        marked = comp[(comp["world"] == world) & comp["family"].isin(["baselines", "clearance"])
                      & comp["significant"]]
        assert svg.count(BC_HIGHER_MARK) == int((marked["direction"] > 0).sum())
        assert svg.count(BC_LOWER_MARK) == int((marked["direction"] < 0).sum())
        assert svg.startswith("<svg")


def test_html_is_self_contained(built) -> None:
    _, _, art = built
    html = art.html
    assert html.count("<figure") == 4
    assert len(re.findall(r'<img [^>]*src="data:image/png;base64,', html)) == 2
    assert html.count("<svg") >= 2
    assert not re.search(r"(src|href)\s*=\s*['\"]?(https?:)?//", html)
    assert "<script" not in html and "<link" not in html and "@import" not in html


def test_html_shows_budget_tables_claims_and_provenance(built) -> None:
    _, _, art = built
    html = art.html
    assert "400.0 s" in html  # the baselines' simulated-time budget
    for name in (*methods.ALL_METHODS, methods.HUMAN):
        assert methods.display_name(name).replace("'", "&#39;") in html
    assert "0123abc" in html and "human_eval_raw" in html and "12.5" in html
    assert "Bonferroni" in html and "0.0250" in html
    assert html.index('id="w-synthetic_train"') < html.index('id="w-synthetic_test"')
    assert "Per training seed" in html and 'id="claims"' in html
    assert re.search(r"<td class=\"(all|some|none)\">\d/2</td>", html)


def test_report_is_deterministic() -> None:
    trials, worlds, demos = synthetic_trials(trials_per_task=3)
    make = lambda: build_report(ReportInputs(trials=trials, worlds={n: w for n, w in
                                worlds.values()}, human_demos=demos),
                                ReportParams(bootstrap_samples=100))
    a, b = make(), make()
    assert a.metrics == b.metrics
    assert a.html == b.html
    assert a.figures == b.figures


def test_protocol_states_the_training_data_options() -> None:
    from bcnav_pipeline.config import Params
    from bcnav_pipeline.report.loaders import protocol

    params = Params()
    params.augment.lateral_shift_m = 0.5
    facts = protocol(params)
    assert facts["augment_lateral_shift_m"] == 0.5
    assert facts["finetune_mirror"] is params.train.finetune.mirror
    assert facts["segment_all_phases"] is params.segment.all_phases
