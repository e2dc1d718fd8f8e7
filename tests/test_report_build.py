"""The report on a synthetic trials table: numbers, significance marks, self-containedness."""

from __future__ import annotations

import json
import math
import re

import numpy as np
import pytest
from eval_factories import synthetic_trials

from bcnav_pipeline.config import ReportParams
from bcnav_pipeline.evaluation import methods as Mth
from bcnav_pipeline.evaluation.metrics import welch_t_test
from bcnav_pipeline.report.build import ReportInputs, build_report


@pytest.fixture(scope="module")
def built():
    trials, worlds, demos = synthetic_trials(trials_per_task=8, seeds=(0, 1))
    inputs = ReportInputs(
        trials=trials, worlds={n: w for n, w in worlds.values()}, human_demos=demos,
        protocol={"success_radius_m": 0.8, "max_decisions": 100, "decision_time_s": 4.0,
                  "baseline_time_budget_s": 400.0, "trials_per_task": 8},
        provenance={"git_sha": "0123abc", "packages": {"numpy": np.__version__}},
        stage_runs={"evaluate": {"duration_s": 12.5, "git_sha": "0123abc", "seeds": {"e": 0}}},
        datasets=[{"suite": "synthetic", "dataset": "human_eval_raw", "episodes": 16,
                   "frames": 640, "fps": 10, "stage": "ingest_human_demos"}],
        params={"evaluate": {"trials_per_task": 8}},
    )
    return trials, build_report(inputs, ReportParams(bootstrap_samples=200))


def test_metrics_match_trials(built) -> None:
    trials, art = built
    world = trials[(trials["world"] == "synthetic_test")]
    bc = world[world["method"] == Mth.PROPOSED]
    boj = world[world["method"] == Mth.BOJARSKI]
    entry = art.metrics["synthetic"]["synthetic_test"]
    assert entry["bc"]["n_trials"] == len(bc) == 2 * 2 * 8
    assert entry["bc"]["success_rate"] == pytest.approx(bc["success"].mean())
    inv = bc.loc[bc["success"], "inv_mhd"]
    assert entry["bc"]["inv_mhd_mean"] == pytest.approx(inv.mean())
    assert entry["bc"]["inv_mhd_se"] == pytest.approx(inv.std(ddof=1) / math.sqrt(len(inv)))
    _, p = welch_t_test(bc["success"].astype(float), boj["success"].astype(float))
    assert entry["bojarski"]["p_success_vs_bc"] == pytest.approx(p)
    assert entry["bojarski"]["alpha_success_vs_bc"] == 0.025  # two baselines
    assert entry["planner"]["alpha_success_vs_bc"] == 0.05 / 4  # four extra rows
    assert entry["bojarski"]["significant_success_vs_bc"] == (p < 0.025)
    assert "p_success_vs_bc" not in entry["bc"]
    assert set(entry) == set(Mth.ALL_METHODS)


def test_metrics_json_serialisable_without_nan(built) -> None:
    _, art = built
    text = json.dumps(art.metrics, allow_nan=False, sort_keys=True)
    assert "NaN" not in text


def test_fig4_marks_exactly_the_significant_baselines(built) -> None:
    _, art = built
    comp = art.summary.comparisons
    for world in ("synthetic_train", "synthetic_test"):
        svg = art.figures[f"synthetic_{world}_fig4.svg"].decode()
        expected = int(comp[(comp["world"] == world) & (comp["family"] == "baselines")]
                       ["significant"].sum())
        assert svg.count("***") == expected
        assert svg.startswith("<svg")


def test_html_is_self_contained(built) -> None:
    _, art = built
    html = art.html
    assert html.count("<figure") == 4
    assert len(re.findall(r"<img [^>]*src='data:image/png;base64,", html)) == 2
    assert html.count("<svg") >= 2
    assert not re.search(r"(src|href)\s*=\s*['\"]?(https?:)?//", html)
    assert "<script" not in html and "<link" not in html and "@import" not in html


def test_html_shows_budget_tables_and_provenance(built) -> None:
    _, art = built
    html = art.html
    assert "400.0 s" in html  # the baselines' simulated-time budget
    for name in Mth.ALL_METHODS:
        assert Mth.display_name(name) in html
    assert "0123abc" in html and "human_eval_raw" in html and "12.5" in html
    assert "Bonferroni" in html and "0.0250" in html
    assert html.index("id='w-synthetic_train'") < html.index("id='w-synthetic_test'")
    assert "Over training seeds" in html


def test_report_is_deterministic() -> None:
    trials, worlds, demos = synthetic_trials(trials_per_task=3)
    make = lambda: build_report(ReportInputs(trials=trials, worlds={n: w for n, w in
                                worlds.values()}, human_demos=demos),
                                ReportParams(bootstrap_samples=100))
    a, b = make(), make()
    assert a.metrics == b.metrics
    assert a.html == b.html
    assert a.figures == b.figures
