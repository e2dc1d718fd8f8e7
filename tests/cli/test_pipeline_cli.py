"""The bcnav CLI: stage list/status/run, exit codes, --params and -S."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest
from conftest import REPO_ROOT as REPO


def bcnav(root, *args, env=None):
    full_env = {**os.environ, "CI": "true", **(env or {})}
    return subprocess.run(
        [sys.executable, "-m", "bcnav_pipeline.cli", *args], cwd=root, env=full_env,
        capture_output=True, text=True, timeout=120,
    )


def test_help_on_every_command(fake_project):
    for args in ([], ["stage"], ["stage", "run"], ["stage", "list"], ["stage", "status"], ["dvc"], ["bench"]):
        out = bcnav(fake_project, *args, "--help")
        assert out.returncode == 0, (args, out.stderr)
        assert "Usage" in out.stdout


def test_stage_list_shows_order_inputs_outputs(fake_project):
    out = bcnav(fake_project, "stage", "list")
    assert out.returncode == 0, out.stderr
    assert out.stdout.index("1. numbers") < out.stdout.index("2. total")
    assert "outputs: datasets/fake/numbers.json" in out.stdout
    assert "inputs:  datasets/fake/numbers.json" in out.stdout


def test_run_all_then_status(fake_project):
    out = bcnav(fake_project, "stage", "run", "all", "-S", "generate.episodes_per_suite=2")
    assert out.returncode == 0, out.stderr
    assert "numbers: ran" in out.stdout and "total: ran" in out.stdout
    assert json.loads((fake_project / "stages/total/sum.json").read_text()) == {"sum": 1}
    status = bcnav(fake_project, "stage", "status", "-S", "generate.episodes_per_suite=2")
    assert "numbers                    up to date" in status.stdout
    stale = bcnav(fake_project, "stage", "status")
    assert "numbers                    stale: params changed: generate.episodes_per_suite" in stale.stdout
    again = bcnav(fake_project, "stage", "run", "all", "-S", "generate.episodes_per_suite=2")
    assert "numbers: up to date" in again.stdout and "total: up to date" in again.stdout


def test_params_file_layers(fake_project, tmp_path):
    layer = tmp_path / "layer.yaml"
    layer.write_text("generate:\n  episodes_per_suite: 4\n  seed: 1\n")
    out = bcnav(fake_project, "stage", "run", "numbers", "--params", str(layer))
    assert out.returncode == 0, out.stderr
    assert json.loads((fake_project / "datasets/fake/numbers.json").read_text()) == [1, 2, 3, 4]


@pytest.mark.parametrize(
    "args, code, message",
    [
        (["stage", "run", "nope"], 2, "unknown stage 'nope'; registered stages: numbers, total"),
        (["stage", "run", "all", "-S", "generate.sed=1"], 2, "unknown key 'generate.sed'"),
        (["stage", "run", "all", "-S", "generate.seed"], 2, "expected key.path=value"),
        (["stage", "frobnicate"], 2, "No such command"),
        (["stage", "run", "total"], 2, "missing input(s) datasets/fake/numbers.json; run numbers first"),
    ],
)
def test_bad_usage_exits_2(fake_project, args, code, message):
    out = bcnav(fake_project, *args)
    assert out.returncode == code, out.stderr
    assert message in out.stderr


def test_bad_params_fail_before_any_stage_runs(fake_project):
    (fake_project / "params.yaml").write_text((fake_project / "params.yaml").read_text() + "bogus: 1\n")
    out = bcnav(fake_project, "stage", "run", "all")
    assert out.returncode == 2
    assert f"{fake_project / 'params.yaml'}: unknown key 'bogus'" in out.stderr
    assert not (fake_project / "stages").exists()


def test_stage_input_error_exits_2(fake_project):
    out = bcnav(fake_project, "stage", "run", "numbers", env={"FAKE_BAD_INPUT": "numbers"})
    assert out.returncode == 2
    assert "numbers.json: corrupt input for numbers" in out.stderr


def test_internal_failure_exits_1(fake_project):
    out = bcnav(fake_project, "stage", "run", "numbers", env={"FAKE_FAIL": "numbers"})
    assert out.returncode == 1
    assert "RuntimeError: numbers failed half-way" in out.stderr


def test_params_show_and_check(fake_project):
    out = bcnav(fake_project, "params", "show", "generate.seed", "-S", "generate.seed=7")
    assert out.returncode == 0 and out.stdout.strip() == "generate.seed: 7"
    bad = bcnav(fake_project, "params", "check", "-S", "nav.lookahead_m=-1")
    assert bad.returncode == 2 and "key 'nav.lookahead_m'" in bad.stderr


def test_progress_is_off_under_ci(monkeypatch):
    from bcnav_pipeline.cli import _common
    from bcnav_pipeline.pipeline import log_progress

    monkeypatch.setenv("CI", "true")
    assert not _common.interactive()
    assert _common.progress_factory() is log_progress


def test_status_shows_the_last_failure_until_a_run_succeeds(fake_project):
    assert bcnav(fake_project, "stage", "run", "all").returncode == 0
    failed = bcnav(fake_project, "stage", "run", "numbers", "--force", env={"FAKE_FAIL": "numbers"})
    assert failed.returncode == 1
    record = json.loads((fake_project / "stages/numbers/failed.json").read_text())
    assert record["error"] == "RuntimeError: numbers failed half-way"
    status = bcnav(fake_project, "stage", "status")
    line = next(line for line in status.stdout.splitlines() if line.startswith("numbers"))
    assert "up to date" in line and record["failed_at"] in line and record["error"] in line
    assert bcnav(fake_project, "stage", "run", "numbers", "--force").returncode == 0
    assert not (fake_project / "stages/numbers/failed.json").exists()
    assert "failed" not in bcnav(fake_project, "stage", "status").stdout


@pytest.mark.parametrize(
    "modules, message",
    [("no_such_stage_module", "cannot import stage module no_such_stage_module"),
     ("json", "stage module json defines neither STAGE nor STAGES"),
     ("broken_stage", "broken_stage.py:2: stage module broken_stage is not valid Python")],
)
def test_a_bad_stage_module_exits_2_with_one_line(fake_project, modules, message):
    (fake_project / "broken_stage.py").write_text("import json\ndef run(ctx) -> None\n")
    out = bcnav(fake_project, "stage", "status", env={"BCNAV_STAGE_MODULES": modules})
    assert out.returncode == 2
    assert message in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_bench_lists_the_benchmarks_and_not_their_helpers() -> None:
    from bcnav_pipeline.cli.bench import _available

    names = _available()
    assert "synthetic_data" not in names
    assert set(names) == {"baselines", "data", "evaluate", "nav", "sim", "train"}
    for name in names:
        assert (REPO / "bcnav_pipeline" / "benchmarks" / f"{name}.py").exists()
