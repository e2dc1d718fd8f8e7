"""The ``report`` stage through the stage runner on a tiny synthetic project."""

from __future__ import annotations

import json

import pandas as pd
import pytest
from eval_factories import SUITE, make_report_project

from bcnav_pipeline.pipeline import Registry, StageInputError, run_stage
from bcnav_pipeline.project import open_project
from bcnav_pipeline.stages import report


def _project(root):
    return open_project(root, registry=Registry([report.STAGE]))


def test_report_stage_writes_page_metrics_and_figures(tmp_path, monkeypatch) -> None:
    root = make_report_project(tmp_path, monkeypatch)
    result = run_stage(_project(root), "report")
    assert result.status == "ran"
    html = (root / "reports" / "index.html").read_text()
    metrics = json.loads((root / "reports" / "metrics.json").read_text())
    trials = pd.read_parquet(root / "stages" / "evaluate" / SUITE / "trials.parquet")
    bc = trials[(trials["world"] == "synthetic_train") & (trials["method"] == "bc")]
    assert metrics["rows"][SUITE]["synthetic_train"]["bc"]["success_rate"] == pytest.approx(
        bc["success"].mean())
    assert metrics["rows"][SUITE]["synthetic_train"]["bc"]["n_trials"] == len(bc)
    figures = sorted(p.name for p in (root / "reports" / "figures").iterdir())
    assert figures == [f"{SUITE}_synthetic_test_fig3.png", f"{SUITE}_synthetic_test_fig4.svg",
                       f"{SUITE}_synthetic_train_fig3.png", f"{SUITE}_synthetic_train_fig4.svg"]
    assert "data:image/png;base64," in html and "<svg" in html
    assert "human_eval_raw" in html  # dataset summary
    run = json.loads((root / "stages" / "report" / "run.json").read_text())
    assert run["records"]["trials"] == len(trials)
    # unchanged inputs: skipped; forced rerun: identical metrics
    assert run_stage(_project(root), "report").status == "skipped"
    before = (root / "reports" / "metrics.json").read_bytes()
    run_stage(_project(root), "report", force=True)
    assert (root / "reports" / "metrics.json").read_bytes() == before


def test_the_study_counts_the_page_names_are_part_of_the_fingerprint(tmp_path, monkeypatch) -> None:
    from bcnav_pipeline.pipeline.status import stale_reasons

    root = make_report_project(tmp_path, monkeypatch)
    run_stage(_project(root), "report")
    changed = open_project(root, overrides=["study.demo_counts=[1, 3]"],
                           registry=Registry([report.STAGE]))
    assert stale_reasons(changed, report.STAGE) == ["params changed: study"]
    assert run_stage(changed, "report").status == "ran"
    html = (root / "reports" / "index.html").read_text()
    assert 'id="study-missing"' in html and "1, 3, 4 human" in html


def test_the_page_states_the_params_of_its_fingerprint_only(tmp_path, monkeypatch) -> None:
    from bcnav_pipeline.pipeline.status import stale_reasons

    root = make_report_project(tmp_path, monkeypatch)
    run_stage(_project(root), "report")
    # where work runs is no part of a result: the page does not state it, nor reruns for it
    workers = open_project(root, overrides=["evaluate.workers=7", "train.workers=5"],
                           registry=Registry([report.STAGE]))
    assert stale_reasons(workers, report.STAGE) == []
    html = (root / "reports" / "index.html").read_text()
    params_block = html[html.index("Parameters the results depend on"):]
    assert "lookahead_m:" in params_block and "lateral_shift_m:" in params_block
    assert "workers:" not in params_block and "checkpoint_every_epochs:" not in params_block
    # a param the results depend on makes the page stale, even where the trials come out the same
    changed = open_project(root, overrides=["nav.lookahead_m=2.5"], registry=Registry([report.STAGE]))
    assert stale_reasons(changed, report.STAGE) == ["params changed: nav"]
    run_stage(changed, "report")
    html = (root / "reports" / "index.html").read_text()
    assert "lookahead_m: 2.5" in html[html.index("Parameters the results depend on"):]


def test_report_stage_bad_trials_table_names_the_file(tmp_path, monkeypatch) -> None:
    root = make_report_project(tmp_path, monkeypatch)
    path = root / "stages" / "evaluate" / SUITE / "trials.parquet"
    pd.read_parquet(path).drop(columns=["inv_mhd"]).to_parquet(path)
    with pytest.raises(StageInputError, match=r"trials\.parquet: missing columns \['inv_mhd'\]"):
        run_stage(_project(root), "report")
    assert not (root / "reports" / "index.html").exists()


def test_two_clean_projects_give_identical_metrics(tmp_path, monkeypatch) -> None:
    roots = [make_report_project(tmp_path / name, monkeypatch) for name in ("a", "b")]
    for root in roots:
        run_stage(_project(root), "report")
    a, b = ((root / "reports" / "metrics.json").read_bytes() for root in roots)
    assert a == b
    figs = [sorted((root / "reports" / "figures").iterdir()) for root in roots]
    assert [p.read_bytes() for p in figs[0]] == [p.read_bytes() for p in figs[1]]
