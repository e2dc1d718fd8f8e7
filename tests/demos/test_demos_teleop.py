"""Keyboard teleop (headless: scripted key sequences through the same key handling) and the
``bcnav demos`` commands."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from bcnav_pipeline.config import RobotParams
from bcnav_pipeline.demos.teleop import (
    KEY_IS_DOWN,
    KEY_LEFT,
    KEY_RIGHT,
    KEY_UP,
    KEY_WAS_TRIGGERED,
    ScriptedKeys,
    TeleopState,
    handle_keys,
    teleop_session,
)

ROBOT = RobotParams()


def test_docstring_examples_hold():
    import doctest

    import bcnav_pipeline.demos.teleop as teleop_module

    result = doctest.testmod(teleop_module)
    assert result.attempted > 0 and result.failed == 0


def test_key_handling_signs_and_speed_steps():
    state = TeleopState()
    v, w, _ = handle_keys({KEY_UP: KEY_IS_DOWN}, state, ROBOT)
    assert (v, w) == pytest.approx((0.6, 0.0))
    _, w, _ = handle_keys({KEY_LEFT: KEY_IS_DOWN}, state, ROBOT)
    assert w == pytest.approx(0.9)  # left is CCW, positive
    _, w, _ = handle_keys({ord("d"): KEY_IS_DOWN}, state, ROBOT)
    assert w == pytest.approx(-0.9)
    _, w, _ = handle_keys({KEY_LEFT: KEY_IS_DOWN, KEY_RIGHT: KEY_IS_DOWN}, state, ROBOT)
    assert w == 0.0
    v, _, faster = handle_keys({ord("+"): KEY_WAS_TRIGGERED, ord("w"): KEY_IS_DOWN}, state, ROBOT)
    assert faster.speed_fraction == pytest.approx(0.7) and v == pytest.approx(0.7)
    # Held (not newly pressed) "+" does not keep accelerating.
    assert handle_keys({ord("+"): KEY_IS_DOWN}, faster, ROBOT)[2].speed_fraction == 0.7
    v, _, _ = handle_keys({ord("s"): KEY_IS_DOWN}, state, ROBOT)
    assert v == 0.0  # the Husky limits allow no reverse
    v, w, _ = handle_keys({ord(" "): KEY_IS_DOWN, KEY_UP: KEY_IS_DOWN}, state, ROBOT)
    assert (v, w) == (0.0, 0.0)
    assert not handle_keys({}, state, ROBOT)[2].done
    assert handle_keys({27: KEY_WAS_TRIGGERED}, state, ROBOT)[2].done


def test_scripted_keys_map_arrows_and_finish_with_q():
    keys = ScriptedKeys([(1, "^<"), (2, "d")])
    assert keys.poll() == {KEY_UP: 3, KEY_LEFT: 3}
    assert keys.poll() == {ord("d"): 3}
    assert keys.poll() == {ord("d"): 1}
    assert keys.poll() == {ord("q"): KEY_WAS_TRIGGERED}


class _Unicycle:
    def __init__(self):
        self.p = np.zeros(3)

    def set_pose(self, x, y, yaw):
        self.p = np.array([x, y, yaw], float)

    @property
    def pose(self):
        return self.p.copy()

    def step(self, v, w):
        x, y, yaw = self.p
        self.p = np.array([x + 0.1 * v * math.cos(yaw), y + 0.1 * v * math.sin(yaw), yaw + 0.1 * w])
        return self.p.copy(), False


def test_session_records_one_sample_per_control_period():
    keys = ScriptedKeys([(10, "w"), (5, "wa")])
    rec = teleop_session(_Unicycle(), keys, (1.0, 1.0, 0.0), (9.0, 9.0), world="w",
                         task_id="t", robot=ROBOT, control_rate_hz=10.0)
    assert len(rec) == 16 and rec.source == "teleop" and rec.extra["ended_by"] == "key"
    np.testing.assert_allclose(np.diff(rec.t_s), 0.1)
    np.testing.assert_allclose(rec.v_mps[:15], 0.6)
    np.testing.assert_allclose(rec.omega_radps[10:15], 0.9)
    assert rec.x_m[10] == pytest.approx(1.6)
    assert rec.yaw_rad[-1] == pytest.approx(0.45)


def test_session_ends_at_the_goal():
    rec = teleop_session(_Unicycle(), ScriptedKeys([(100, "w")]), (1.0, 1.0, 0.0), (3.0, 1.0),
                         world="w", task_id="t", robot=ROBOT, control_rate_hz=10.0,
                         goal_tolerance_m=0.3)
    assert rec.extra["ended_by"] == "goal" and rec.x_m[-1] >= 2.7


def _run(*args):
    from bcnav_pipeline.cli.demos import app

    return CliRunner().invoke(app, list(args))


def test_cli_teleop_headless_records_an_ingestable_recording(tmp_path, monkeypatch):
    pytest.importorskip("pybullet")
    monkeypatch.chdir(tmp_path)
    (tmp_path / "keys.json").write_text(json.dumps([[5, "w"], [40, "^"], [1, "q"]]))
    result = _run("teleop", "--world", "simple_train", "--task", "human_1", "--out", "raw",
                  "--keys", "keys.json", "--name", "drive1", "--dataset", "episode")
    assert result.exit_code == 0, result.output
    from bcnav_pipeline.data.reader import load_lerobot, read_episodes

    assert load_lerobot(tmp_path / "episode").num_frames == 46
    (episode,) = read_episodes(tmp_path / "episode")
    assert episode.metadata.source == "teleop" and episode.metadata.task_id == "human_1"
    path = tmp_path / "raw/simple_train/human_1/drive1.teleop.parquet"
    table = pd.read_parquet(path)
    assert list(table.columns) == ["t", "x", "y", "yaw", "v", "omega"] and len(table) == 46
    # human_1 starts facing +y: 4.5 s at 0.6 m/s = 2.7 m north of its start.
    from bcnav_pipeline.worlds import load_world

    task = load_world("simple_train").tasks["human_1"]
    assert task.start_yaw_rad == pytest.approx(math.pi / 2, abs=1e-4)
    assert table["y"].iloc[-1] == pytest.approx(task.start_xy_m[1] + 2.7, abs=1e-6)
    assert "1 segments of 2 m" in result.output
    check = _run("check", str(path), "--world", "simple_train", "--task", "human_1")
    assert check.exit_code == 0 and check.output.startswith("ok: simple_train/human_1")


def test_cli_check_rejects_a_bad_recording_with_exit_2(tmp_path):
    path = tmp_path / "short.csv"
    pd.DataFrame({"t": [0.0, 1.0], "x": [5.0, 5.5], "y": [1.5, 1.5], "yaw": [0, 0]}).to_csv(
        path, index=False)
    result = _run("check", str(path), "--world", "simple_train", "--task", "human_1")
    assert result.exit_code == 2
    assert "short.csv: no full 2 m segment" in result.output
    result = _run("check", str(path), "--world", "simple_train", "--task", "nope")
    assert result.exit_code == 2 and "has no task 'nope'" in result.output


def test_cli_script_writes_the_raw_layout(tmp_path):
    pytest.importorskip("pybullet")
    result = _run("script", "--world", "simple_train", "--task", "human_2", "--out",
                  str(tmp_path), "--count", "2")
    assert result.exit_code == 0, result.output
    files = sorted(p.name for p in (tmp_path / "simple_train/human_2").iterdir())
    assert files == ["demo_00.csv", "demo_01.csv"]


def test_cli_layout_explains_the_folders():
    result = _run("layout")
    assert result.exit_code == 0 and "<world>/<task_id>/<name>.csv" in result.output


@pytest.fixture
def display(monkeypatch):
    """The current X display, else a private Xvfb started for this test."""
    if os.environ.get("DISPLAY"):
        yield os.environ["DISPLAY"]
        return
    if shutil.which("Xvfb") is None:
        pytest.skip("needs a display: no DISPLAY and no Xvfb (apt-get install xvfb)")
    number = 90 + os.getpid() % 500
    server = subprocess.Popen(["Xvfb", f":{number}", "-screen", "0", "1024x768x24", "-nolisten", "tcp"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 20
    while not Path(f"/tmp/.X11-unix/X{number}").exists():
        if server.poll() is not None or time.monotonic() > deadline:
            server.kill()
            pytest.skip("Xvfb did not start")
        time.sleep(0.05)
    monkeypatch.setenv("DISPLAY", f":{number}")
    try:
        yield f":{number}"
    finally:
        server.terminate()
        server.wait(timeout=10)


def test_gui_viewer_opens_and_follows_the_robot(display):
    from bcnav_pipeline.sim.teleop_gui import PybulletViewer
    from bcnav_pipeline.worlds.loader import load_world

    viewer = PybulletViewer(load_world("simple_train"), ROBOT)
    try:
        viewer.show(np.array([5.0, 1.5, 1.0]))
        assert isinstance(dict(viewer.poll()), dict)
    finally:
        viewer.close()
