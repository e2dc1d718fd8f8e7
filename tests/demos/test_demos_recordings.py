"""Recordings: pose logs, ROS bags, validation and resampling (bcnav_pipeline.demos)."""

import doctest
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

import bcnav_pipeline.demos.resample as resample_module
import bcnav_pipeline.demos.rosbag_log as rosbag_module
from bcnav_pipeline.demos.layout import RecordingFile, discover_recordings, read_recording
from bcnav_pipeline.demos.pose_log import read_pose_log, write_pose_log
from bcnav_pipeline.demos.recording import RecordingError, recording_from_arrays
from bcnav_pipeline.demos.resample import resample_to_rate
from bcnav_pipeline.demos.rosbag_log import read_rosbag, scan_to_beams
from bcnav_pipeline.demos.validate import validate_recording
from bcnav_pipeline.worlds.model import World
from recording_factories import write_bag

WORLD = World.model_validate({
    "name": "tiny",
    "size_xy_m": [10.0, 6.0],
    "obstacles": [{"name": "box", "label": "blue_box", "center_xy_m": [5.0, 5.0],
                   "size_xy_m": [1.0, 1.0]}],
    "target_labels": ["blue_box"],
    "tasks": {"h1": {"kind": "human", "start_xy_m": [1.0, 1.0], "goal_xy_m": [8.0, 1.0]}},
    "spawn_regions": [{"min_xy_m": [0.5, 0.5], "max_xy_m": [9.5, 3.0]}],
})
LIMITS = {"max_speed_mps": 2.0, "max_jump_m": 0.5, "displacement_m": 2.0}


def _straight(n=41, speed=0.5, rate=10.0, **kw):
    t = np.arange(n) / rate
    poses = np.stack([1.0 + speed * t, np.ones(n), np.zeros(n)], axis=1)
    return recording_from_arrays(t, poses, world="tiny", task_id="h1", source="csv",
                                 origin="demo.csv", **kw)


def test_docstring_examples_hold():
    for module in (resample_module, rosbag_module):
        result = doctest.testmod(module)
        assert result.attempted > 0 and result.failed == 0


@pytest.mark.parametrize("suffix", [".csv", ".parquet"])
def test_pose_log_round_trip(tmp_path, suffix):
    rec = _straight(v_mps=np.full(41, 0.5), omega_radps=np.zeros(41))
    path = write_pose_log(rec, tmp_path / f"a{suffix}")
    back = read_pose_log(path, world="tiny", task_id="h1")
    np.testing.assert_allclose(back.t_s, rec.t_s)
    np.testing.assert_allclose(back.poses_xyyaw, rec.poses_xyyaw)
    np.testing.assert_allclose(back.v_mps, 0.5)
    assert back.source == "csv" and back.origin == str(path)


def test_pose_log_accepts_unit_suffixed_columns_without_controls(tmp_path):
    path = tmp_path / "b.csv"
    pd.DataFrame({"t_s": [0, 1], "x_m": [1, 2], "y_m": [1, 1], "yaw_rad": [0, 0]}).to_csv(path)
    rec = read_pose_log(path, world="tiny", task_id="h1")
    assert rec.v_mps is None and rec.x_m.tolist() == [1.0, 2.0]


def test_pose_log_errors_name_file_and_column(tmp_path):
    path = tmp_path / "c.csv"
    pd.DataFrame({"t": [0, 1], "x": [1, 2], "y": [1, 1]}).to_csv(path, index=False)
    with pytest.raises(RecordingError, match=r"c\.csv: missing column\(s\) yaw"):
        read_pose_log(path, world="tiny", task_id="h1")
    pd.DataFrame({"t": [0, 1], "x": [1, "a"], "y": [1, 1], "yaw": [0, 0]}).to_csv(path, index=False)
    with pytest.raises(RecordingError, match="column x is not numeric at row 1"):
        read_pose_log(path, world="tiny", task_id="h1")
    pd.DataFrame({"t": [0], "x": [1], "y": [1], "yaw": [0], "v": [0]}).to_csv(path, index=False)
    with pytest.raises(RecordingError, match="v and omega come together"):
        read_pose_log(path, world="tiny", task_id="h1")


def test_valid_recording_passes():
    validate_recording(_straight(), WORLD, **LIMITS)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        (lambda r: r.with_(t_s=np.r_[r.t_s[:5], r.t_s[4], r.t_s[6:]]),
         "time is not strictly increasing at sample 5"),
        (lambda r: r.with_(x_m=np.r_[r.x_m[:3], np.nan, r.x_m[4:]]), "column x is not finite at sample 3"),
        (lambda r: r.with_(x_m=np.r_[r.x_m[:10], r.x_m[10:] + 1.0]),
         "teleport jump of 1.050 m between samples 9 and 10"),
        (lambda r: r.with_(t_s=r.t_s * 0.1), "implausible speed 5.000 m/s"),
        (lambda r: r.with_(v_mps=np.full(41, 3.0), omega_radps=np.zeros(41)),
         "implausible logged speed v=3.000 m/s at sample 0"),
        (lambda r: r.with_(y_m=r.y_m - 1.5), r"pose \(1.00, -0.50\) at sample 0 lies outside world"),
        (lambda r: r.with_(x_m=r.x_m[:1].repeat(41) + np.linspace(0, 1.5, 41)),
         "no full 2 m segment"),
        (lambda r: r.with_(task_id="nope"), "world 'tiny' has no task 'nope'"),
        (lambda r: r.with_(t_s=r.t_s[:1], x_m=r.x_m[:1], y_m=r.y_m[:1], yaw_rad=r.yaw_rad[:1]),
         "needs at least 2 samples"),
    ],
)
def test_bad_recordings_are_rejected_with_file_and_reason(change, message):
    with pytest.raises(RecordingError, match=r"^demo\.csv: .*" + message):
        validate_recording(change(_straight()), WORLD, **LIMITS)


def test_resample_derives_controls_and_unwraps_yaw():
    # 1 Hz log turning through +-pi: yaw 3.0 -> -3.0 rad is +0.283 rad, not -6 rad.
    t = np.array([0.0, 1.0, 2.0])
    poses = np.array([[0, 0, 3.0], [1, 0, -3.0], [2, 0, -2.9]])
    rec = recording_from_arrays(t, poses, world="tiny", task_id="h1", source="csv", origin="x")
    track = resample_to_rate(rec, 2.0)
    assert track.t_s.tolist() == [0.0, 0.5, 1.0, 1.5, 2.0]
    step = 2 * math.pi - 6.0
    assert track.poses_xyyaw[1, 2] == pytest.approx(3.0 + step / 2)
    assert track.poses_xyyaw[2, 2] == pytest.approx(-3.0)
    assert track.omega_radps[0] == pytest.approx(step / 2 / 0.5)
    # Moving +x with heading ~pi: the forward speed is negative (driving backwards).
    assert track.v_mps[0] == pytest.approx(0.5 * math.cos(3.0) / 0.5)
    assert len(track.v_mps) == 5 and track.v_mps[-1] == track.v_mps[-2]


def test_resample_uses_logged_controls_and_holds_lidar():
    rec = _straight(n=3, rate=1.0, v_mps=np.array([0.0, 1.0, 1.0]),
                    omega_radps=np.array([0.2, 0.2, 0.0]),
                    lidar_m=np.array([[1.0] * 72, [2.0] * 72, [3.0] * 72]))
    track = resample_to_rate(rec, 2.0)
    np.testing.assert_allclose(track.v_mps, [0.0, 0.5, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(track.omega_radps, [0.2, 0.2, 0.2, 0.1, 0.0])
    assert track.lidar_m[:, 0].tolist() == [1.0, 1.0, 2.0, 2.0, 3.0]


def test_scan_to_beams_takes_minimum_within_half_a_beam():
    # Rays at -2, 0, +2, +4 deg (4 deg spacing around beam 0), beam width 5 deg.
    ranges = np.array([4.0, 5.0, 3.0, 2.0])
    out = scan_to_beams(ranges, math.radians(-2), math.radians(2), 0.1, 30.0, 72, 10.0)
    assert out[0] == 3.0 and out[1] == 2.0 and out[71] == 10.0 and out[2] == 10.0


@pytest.mark.parametrize("ros1", [True, False], ids=["ros1", "ros2"])
def test_rosbag_odometry_twist_and_scan(tmp_path, ros1):
    path = tmp_path / ("demo.bag" if ros1 else "demo_ros2")
    write_bag(path, ros1)
    rec = read_rosbag(path, world="tiny", task_id="h1")
    assert len(rec) == 31 and rec.source == "rosbag"
    assert rec.t_s[1] - rec.t_s[0] == pytest.approx(0.1)
    np.testing.assert_allclose(rec.x_m, 1.0 + 0.08 * np.arange(31))
    np.testing.assert_allclose(rec.yaw_rad, 0.0, atol=1e-12)
    np.testing.assert_allclose(rec.v_mps, 0.8)  # from /cmd_vel, not the odometry twist
    np.testing.assert_allclose(rec.omega_radps, 0.1)
    assert rec.lidar_m.shape == (31, 72)
    assert rec.lidar_m[4, 0] == pytest.approx(2.0) and rec.lidar_m[5, 0] == pytest.approx(2.5)
    validate_recording(rec, WORLD, **LIMITS)


def test_rosbag_without_twist_uses_odometry_twist(tmp_path):
    path = tmp_path / "demo.bag"
    write_bag(path, ros1=True, with_twist=False, with_scan=False)
    rec = read_rosbag(path, world="tiny", task_id="h1")
    np.testing.assert_allclose(rec.v_mps, 0.7)


def test_rosbag_errors(tmp_path):
    bad = tmp_path / "junk.bag"
    bad.write_bytes(b"not a bag")
    with pytest.raises(RecordingError, match=r"junk\.bag: cannot read bag"):
        read_rosbag(bad, world="tiny", task_id="h1")
    path = tmp_path / "demo.bag"
    write_bag(path, ros1=True)
    with pytest.raises(RecordingError, match="no topic '/other' of type nav_msgs/msg/Odometry"):
        read_rosbag(path, world="tiny", task_id="h1", odom_topic="/other")


def test_discover_follows_the_layout(tmp_path):
    task_dir = tmp_path / "tiny" / "h1"
    task_dir.mkdir(parents=True)
    write_pose_log(_straight(), task_dir / "a.csv")
    write_pose_log(_straight(), task_dir / "b.teleop.parquet")
    write_bag(task_dir / "c.bag", ros1=True)
    write_bag(task_dir / "d", ros1=False)
    (task_dir / "README.md").write_text("notes")
    found = discover_recordings(tmp_path)
    assert [(f.path.name, f.world, f.task_id, f.fmt) for f in found] == [
        ("a.csv", "tiny", "h1", "pose_log"), ("b.teleop.parquet", "tiny", "h1", "teleop"),
        ("c.bag", "tiny", "h1", "rosbag"), ("d", "tiny", "h1", "rosbag")]
    assert [read_recording(f).source for f in found] == ["csv", "teleop", "rosbag", "rosbag"]
    (task_dir / "notes.txt").write_text("?")
    with pytest.raises(RecordingError, match=r"notes\.txt: not a recording"):
        discover_recordings(tmp_path)
    with pytest.raises(RecordingError, match="recordings folder not found"):
        discover_recordings(tmp_path / "missing")
    assert isinstance(found[0], RecordingFile)
