"""``bcnav study demos``: one cached sub-project per demo count, the main project as parent,
the study's trials table and its report section; on tiny stand-in stages and synthetic trials."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pandas as pd
import pytest
import yaml
from eval_factories import make_report_project, synthetic_trials

from bcnav_pipeline.evaluation.methods import ALL_METHODS
from bcnav_pipeline.pipeline import Registry, Stage, StageInputError, run_stage
from bcnav_pipeline.project import open_project
from bcnav_pipeline.report.study import STUDY_TRIALS, load_study
from bcnav_pipeline.stages import report as report_stage
from bcnav_pipeline.study.demos import counts, run_study, sub_root

SUITE = "synthetic"
PLANNER, HUMAN = f"datasets/{SUITE}/planner.json", f"datasets/{SUITE}/human.json"
TRIALS = f"stages/evaluate/{SUITE}/trials.parquet"
CALLS: list[tuple[str, str]] = []


def _planner(ctx) -> None:
    CALLS.append(("generate_planner_demos", ctx.root.name))
    ctx.output_path(PLANNER).write_text(json.dumps(ctx.params.generate.seed))


def _ingest(ctx) -> None:
    CALLS.append(("ingest_human_demos", ctx.root.name))
    ctx.output_path(HUMAN).write_text(json.dumps(ctx.params.ingest.demos_per_task))


def _evaluate(ctx) -> None:
    """Synthetic trials of evaluate.methods, drawn with the human demo count as seed."""
    count = json.loads(ctx.input_path(HUMAN).read_text())
    CALLS.append(("evaluate", ctx.root.name))
    wanted = tuple(m for m in ALL_METHODS if m in ctx.params.evaluate.methods)
    trials, _, _ = synthetic_trials(suite=SUITE, methods=wanted, seeds=tuple(ctx.params.train.seeds),
                                    trials_per_task=3, seed=count)
    trials.to_parquet(ctx.output_path(TRIALS), index=False)


STAGES = [
    Stage(name="generate_planner_demos", run=_planner, params=("generate.seed",), outputs=lambda p: [PLANNER]),
    Stage(name="ingest_human_demos", run=_ingest, params=("ingest.demos_per_task",), outputs=lambda p: [HUMAN]),
    Stage(name="evaluate", run=_evaluate, params=("train.seeds", "evaluate.methods"),
          inputs=lambda p: [PLANNER, HUMAN], outputs=lambda p: [TRIALS]),
    report_stage.STAGE,
]


@pytest.fixture
def root(tmp_path, monkeypatch):
    root = make_report_project(tmp_path, monkeypatch)
    (root / TRIALS).unlink()
    params = yaml.safe_load((root / "params.yaml").read_text())
    params.update(ingest={"demos_per_task": 4}, study={"demo_counts": [1, 2]}, train={"seeds": [0, 1]})
    (root / "params.yaml").write_text(yaml.safe_dump(params))
    return root


def project(root, *overrides):
    return open_project(root=root, overrides=list(overrides), registry=Registry(STAGES))


def test_study_runs_each_count_once_and_reuses_the_count_free_stages(root):
    main = project(root)
    assert counts(main.params) == [1, 2, 4]
    CALLS.clear()
    record = run_study(main)
    # the planner stage ran in the main project only; the others took its output over
    assert [c for c in CALLS if c[0] == "generate_planner_demos"] == [("generate_planner_demos", "project")]
    assert sorted(c[1] for c in CALLS if c[0] == "evaluate") == ["demos-1", "demos-2", "project"]
    for k in (1, 2):
        sub = sub_root(root, k)
        assert record["runs"][str(k)]["stages"]["generate_planner_demos"] == "carried"
        assert (sub / PLANNER).stat().st_ino == (root / PLANNER).stat().st_ino
        params = yaml.safe_load((sub / "params.yaml").read_text())
        assert params["ingest"]["demos_per_task"] == k
        assert params["train"]["methods"] == ["bc"] and params["evaluate"]["methods"] == ["bc"]
        assert json.loads((sub / HUMAN).read_text()) == k
    assert record["runs"]["4"]["root"] == "."

    table = pd.read_parquet(root / STUDY_TRIALS)
    assert sorted(set(table["human_demos"])) == [1, 2, 4]
    assert set(table["method"]) == {"bc"} and sorted(set(table["seed"])) == [0, 1]
    study = load_study(root / STUDY_TRIALS)
    main_bc = pd.read_parquet(root / TRIALS).query("method == 'bc'")
    assert len(study[4]) == len(main_bc)

    metrics = json.loads((root / "reports/metrics.json").read_text())
    worlds = metrics["study"][SUITE]
    assert set(worlds) == {"synthetic_train", "synthetic_test"}
    assert all(set(per_count) == {"1", "2", "4"} for per_count in worlds.values())
    assert set(worlds["synthetic_train"]["1"]) == {"target_clearance_m", "inv_mhd", "success"}
    html = (root / "reports/index.html").read_text()
    assert 'id="study"' in html and 'class="study"' in html and 'id="study-missing"' not in html
    assert sorted(p.name for p in (root / "reports/figures").glob("*_study_demos.svg")) == [
        f"{SUITE}_synthetic_test_study_demos.svg", f"{SUITE}_synthetic_train_study_demos.svg"]
    assert json.loads((root / "stages/study/demos/study.json").read_text())["counts"] == [1, 2, 4]

    # a rerun with nothing changed computes nothing
    CALLS.clear()
    again = run_study(project(root))
    assert CALLS == []
    assert all(s == "skipped" for run in again["runs"].values() for s in run["stages"].values())
    assert again["report"] == "skipped"
    # one more count: only its sub-project runs
    CALLS.clear()
    run_study(project(root, "study.demo_counts=[1, 2, 3]"))
    assert CALLS == [("ingest_human_demos", "demos-3"), ("evaluate", "demos-3")]
    assert sorted(set(pd.read_parquet(root / STUDY_TRIALS)["human_demos"])) == [1, 2, 3, 4]


def test_study_refuses_recordings(root):
    with pytest.raises(StageInputError, match="ingest.source"):
        run_study(project(root, "ingest.source=recordings"))
    assert not (root / "stages/study").exists()


def test_report_without_the_study_says_how_to_run_it_and_writes_the_headline(root):
    main = project(root)
    for name in ("generate_planner_demos", "ingest_human_demos", "evaluate", "report"):
        run_stage(main, name)
    html = (root / "reports/index.html").read_text()
    assert 'id="study-missing"' in html and 'class="study"' not in html
    metrics = json.loads((root / "reports/metrics.json").read_text())
    assert "study" not in metrics
    assert json.loads((root / "reports/headline.json").read_text()) == metrics["headline"]
    # the study's table is an optional input: once written, the report is stale
    run_study(main)
    assert run_stage(project(root), "report").status == "skipped"
    (root / STUDY_TRIALS).unlink()
    assert run_stage(project(root), "report").status == "ran"
    assert 'id="study-missing"' in (root / "reports/index.html").read_text()


def test_a_bad_study_table_fails_naming_the_file(root):
    main = project(root)
    run_study(main)
    pd.DataFrame({"x": [1]}).to_parquet(root / STUDY_TRIALS)
    with pytest.raises(StageInputError, match="trials.parquet"):
        run_stage(project(root), "report")


def _bcnav(root, *args):
    env = {**os.environ, "CI": "true"}
    return subprocess.run([sys.executable, "-m", "bcnav_pipeline.cli", *args], cwd=root, env=env,
                          capture_output=True, text=True, timeout=120)


def test_cli_help_and_bad_input_exit_2(root):
    assert _bcnav(root, "study", "demos", "--help").returncode == 0
    assert _bcnav(root, "study", "--help").returncode == 0
    out = _bcnav(root, "study", "demos", "-S", "ingest.source=recordings")
    assert out.returncode == 2 and "ingest.source" in out.stderr
    out = _bcnav(root, "study", "demos", "--counts", "0,1")
    assert out.returncode == 2 and "study.demo_counts" in out.stderr
    assert not (root / "stages/study").exists()
