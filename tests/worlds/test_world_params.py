"""World names in params are checked when params load, before any stage runs: every suite's
worlds must exist and validate for the configured robot; errors name the params file (or -S
override) and the key, and the CLI exits 2 with one line, writing nothing."""

import os
import subprocess
import sys

import pytest
import yaml

from bcnav_pipeline.config import ParamsError, load_params


def _params_file(tmp_path, train_world="simple_train", test_world="simple_test"):
    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump({"suites": {"simple": {"train_world": train_world,
                                                          "test_world": test_world}}}))
    return path


def _bad_world(folder, name="bad_room"):
    """A 6 x 4 m room whose only task starts inside its box."""
    data = {
        "size_xy_m": [6.0, 4.0],
        "target_labels": ["blue_box"],
        "obstacles": [{"name": "box", "label": "blue_box", "center_xy_m": [3.0, 2.0],
                       "size_xy_m": [1.0, 1.0]}],
        "tasks": {"eval_1": {"kind": "eval", "start_xy_m": [3.0, 2.0], "goal_xy_m": [5.0, 2.0]}},
        "spawn_regions": [{"min_xy_m": [0.5, 0.5], "max_xy_m": [1.5, 3.5]}],
    }
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_builtin_suites_load():
    params = load_params([])
    assert sorted(params.suites) == ["simple", "urban"]


def test_unknown_world_in_a_params_file(tmp_path):
    path = _params_file(tmp_path, test_world="atlantis")
    with pytest.raises(ParamsError) as info:
        load_params([path])
    assert str(info.value) == (f"{path}: key 'suites.simple.test_world': unknown world 'atlantis'; "
                               "known worlds: simple_test, simple_train, urban_test, urban_train")


def test_unknown_world_in_an_override(tmp_path):
    path = _params_file(tmp_path)
    with pytest.raises(ParamsError, match=r"^-S suites\.simple\.train_world=atlantis: key "
                                          r"'suites\.simple\.train_world': unknown world 'atlantis'"):
        load_params([path], ["suites.simple.train_world=atlantis"])


def test_world_that_fails_validation(tmp_path, monkeypatch):
    world_path = _bad_world(tmp_path / "worlds")
    monkeypatch.setenv("BCNAV_WORLDS_PATH", str(tmp_path / "worlds"))
    path = _params_file(tmp_path, train_world="bad_room")
    with pytest.raises(ParamsError) as info:
        load_params([path])
    assert str(info.value) == (
        f"{path}: key 'suites.simple.train_world': {world_path}: task 'eval_1': start (3, 2) at yaw "
        "0.000 rad: the 0.99 x 0.67 m robot footprint stands inside obstacle 'box'")


def test_worlds_are_checked_with_the_configured_robot(tmp_path):
    path = _params_file(tmp_path)
    with pytest.raises(ParamsError, match=r"key 'suites\.simple\.train_world': .*simple_train\.yaml: "
                                          r".*the 4 x 0\.67 m robot footprint"):
        load_params([path], ["sim.robot.length_m=4.0"])


def _bcnav(root, *args, env):
    return subprocess.run([sys.executable, "-m", "bcnav_pipeline.cli", *args], cwd=root,
                          env={**os.environ, "CI": "true", **env}, capture_output=True, text=True,
                          timeout=120)


def _snapshot(root):
    return {p.relative_to(root): (p.read_bytes(), p.stat().st_mtime_ns)
            for p in sorted(root.rglob("*")) if p.is_file() and "__pycache__" not in p.parts}


def test_cli_bad_suite_world_exits_2_and_changes_nothing(fake_project, tmp_path):
    world_path = _bad_world(tmp_path / "worlds")
    env = {"BCNAV_WORLDS_PATH": str(tmp_path / "worlds")}
    assert _bcnav(fake_project, "stage", "run", "all", env=env).returncode == 0
    before = _snapshot(fake_project)
    assert any(str(p).startswith("stages") for p in before)

    status = _bcnav(fake_project, "stage", "status", "-S", "suites.simple.test_world=atlantis", env=env)
    assert status.returncode == 2
    assert status.stderr.strip().splitlines() == [
        "error: -S suites.simple.test_world=atlantis: key 'suites.simple.test_world': unknown world "
        "'atlantis'; known worlds: bad_room, simple_test, simple_train, urban_test, urban_train"]
    assert _snapshot(fake_project) == before

    params = fake_project / "params.yaml"
    text = params.read_text()
    assert "train_world: urban_train" in text
    params.write_text(text.replace("train_world: urban_train", "train_world: bad_room"))
    before = _snapshot(fake_project)
    for args in (["stage", "status"], ["stage", "run", "all"]):
        out = _bcnav(fake_project, *args, env=env)
        assert out.returncode == 2, out.stderr
        assert out.stderr.strip().splitlines() == [
            f"error: {params}: key 'suites.urban.train_world': {world_path}: task 'eval_1': start "
            "(3, 2) at yaw 0.000 rad: the 0.99 x 0.67 m robot footprint stands inside obstacle 'box'"]
        assert "Traceback" not in out.stdout + out.stderr
    assert _snapshot(fake_project) == before
