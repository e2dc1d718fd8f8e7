"""dvc.yaml generation, the consistency check, and a real `dvc repro`."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from bcnav_pipeline.pipeline.dvc import check_dvc_yaml, render_dvc_yaml
from bcnav_pipeline.project import open_project
from conftest import fake_registry

REPO = Path(__file__).resolve().parents[2]


def test_generated_dvc_yaml_matches_registry(fake_project):
    proj = open_project(root=fake_project, registry=fake_registry())
    (fake_project / "dvc.yaml").write_text(render_dvc_yaml(proj))
    assert check_dvc_yaml(proj) == []
    stages = yaml.safe_load((fake_project / "dvc.yaml").read_text())["stages"]
    assert stages["numbers"] == {
        "cmd": "bcnav stage run numbers --force",
        "deps": ["fake_stages.py"],
        "params": ["generate.seed", "generate.episodes_per_suite"],
        "outs": ["datasets/fake/numbers.json"],
    }
    assert stages["total"]["deps"] == ["datasets/fake/numbers.json", "fake_stages.py"]


def test_check_reports_disagreement(fake_project):
    proj = open_project(root=fake_project, registry=fake_registry())
    data = yaml.safe_load(render_dvc_yaml(proj))
    data["stages"]["total"]["outs"] = ["elsewhere.json"]
    del data["stages"]["numbers"]
    data["stages"]["ghost"] = {"cmd": "true"}
    (fake_project / "dvc.yaml").write_text(yaml.safe_dump(data))
    problems = check_dvc_yaml(proj)
    assert any("stage numbers is registered but missing" in p for p in problems)
    assert any("stage ghost is in dvc.yaml but not registered" in p for p in problems)
    assert any("stage total field outs" in p for p in problems)


def test_repository_dvc_yaml_matches_the_registry():
    """The committed dvc.yaml agrees with the built-in stages (regenerate with `bcnav dvc generate`)."""
    proj = open_project(root=REPO)
    assert check_dvc_yaml(proj) == []


def test_cli_check_exit_code(fake_project):
    env = {**os.environ, "CI": "true"}
    run = lambda *a: subprocess.run([sys.executable, "-m", "bcnav_pipeline.cli", "dvc", *a], cwd=fake_project, env=env, capture_output=True, text=True)
    assert run("check").returncode == 1
    assert run("generate").returncode == 0
    out = run("check")
    assert out.returncode == 0 and "matches" in out.stdout


@pytest.mark.skipif(shutil.which("dvc", path=str(Path(sys.executable).parent)) is None, reason="dvc not installed")
def test_real_dvc_repro_then_nothing_to_do(fake_project):
    env = {
        **os.environ,
        "CI": "true",
        "DVC_NO_ANALYTICS": "1",
        "DVC_SITE_CACHE_DIR": str(fake_project / ".dvc-site"),
        "PATH": f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}",
    }
    dvc = lambda *a: subprocess.run(["dvc", *a], cwd=fake_project, env=env, capture_output=True, text=True, timeout=300)
    subprocess.run([sys.executable, "-m", "bcnav_pipeline.cli", "dvc", "generate"], cwd=fake_project, env=env, check=True)
    assert dvc("init", "--no-scm").returncode == 0
    dvc("config", "core.analytics", "false")
    dvc("config", "core.check_update", "false")
    first = dvc("repro")
    assert first.returncode == 0, first.stdout + first.stderr
    assert "Running stage 'numbers'" in first.stdout and "Running stage 'total'" in first.stdout
    assert (fake_project / "stages/total/sum.json").exists()
    assert (fake_project / "dvc.lock").exists()
    second = dvc("repro")
    assert second.returncode == 0, second.stderr
    assert "Running stage" not in second.stdout
    assert "didn't change, skipping" in second.stdout
