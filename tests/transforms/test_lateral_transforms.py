"""Lateral corrective frames (bcnav_pipeline.transforms.lateral) and their place in augment."""

import doctest
import math

import numpy as np
import pytest

import bcnav_pipeline.transforms.lateral as lateral_module
from bcnav_pipeline.actions import waypoint_angles_rad
from bcnav_pipeline.config import ActionParams
from bcnav_pipeline.constants import FRAME_TYPES
from bcnav_pipeline.transforms.augment import DecisionSamples, augment_episode
from bcnav_pipeline.transforms.lateral import lateral_frames, shift_sideways

P = ActionParams()
LEFT, RIGHT = FRAME_TYPES.index("lateral_left"), FRAME_TYPES.index("lateral_right")


def test_docstring_examples_hold():
    result = doctest.testmod(lateral_module)
    assert result.attempted > 0 and result.failed == 0


def _drive(k: int = 4, yaw: float = 0.0) -> DecisionSamples:
    """k decisions 2 m apart along a straight line at heading ``yaw``, lidar row k = k."""
    d = 2.0 * np.arange(k)
    pose = np.stack([d * math.cos(yaw), d * math.sin(yaw), np.full(k, yaw)], axis=1)
    lidar = np.repeat(np.arange(k, dtype=np.float64)[:, None], 72, axis=1)
    return DecisionSamples(pose, lidar, np.zeros((k, 72)), np.zeros(k), 10.0 - d,
                           np.full(k, 4, dtype=np.int64))


def _scan_recorder():
    poses = []

    def scan(pose):
        poses.append(np.array(pose))
        return np.full(72, 7.0), np.ones(72)

    return scan, poses


@pytest.mark.parametrize("yaw", [0.0, 1.0, -2.5])
def test_a_shift_is_perpendicular_to_the_heading_and_keeps_it(yaw):
    pose = np.array([[3.0, -1.0, yaw]])
    left, right = shift_sideways(pose, 0.5), shift_sideways(pose, -0.5)
    for shifted, sign in ((left, 1.0), (right, -1.0)):
        delta = shifted[0, :2] - pose[0, :2]
        assert np.hypot(*delta) == pytest.approx(0.5)
        # the offset points along the robot's +y axis (left) for a positive shift
        assert delta @ np.array([-math.sin(yaw), math.cos(yaw)]) == pytest.approx(0.5 * sign)
        assert shifted[0, 2] == yaw


def test_labels_point_from_the_shifted_pose_to_the_demonstrated_segment_end():
    s = _drive(yaw=0.7)
    scan, scanned = _scan_recorder()
    left = lateral_frames(s, 1.0, (20.0, 20.0), P, scan, collides=lambda pose: False)
    right = lateral_frames(s, -1.0, (20.0, 20.0), P, scan, collides=lambda pose: False)
    angles = np.degrees(waypoint_angles_rad(P))
    # 1 m beside a 2 m segment its end lies atan(1/2) = 26.6 deg towards the path: one class over
    assert left.samples.action[:3].tolist() == [3, 3, 3] and angles[3] == -22.5
    assert right.samples.action[:3].tolist() == [5, 5, 5]
    assert left.valid.tolist() == [True, True, True, False]  # the last decision has no end
    assert len(scanned) == 6
    np.testing.assert_allclose(scanned[0], shift_sideways(s.pose_xyyaw[:1], 1.0)[0])
    assert left.samples.lidar_m[:3].tolist() == [[7.0] * 72] * 3
    np.testing.assert_array_equal(left.samples.lidar_m[3], s.lidar_m[3])  # invalid: unchanged
    np.testing.assert_array_equal(left.samples.pose_xyyaw[3], s.pose_xyyaw[3])


def test_goal_features_are_those_of_the_shifted_pose():
    s = _drive()
    scan, _ = _scan_recorder()
    f = lateral_frames(s, 0.5, (10.0, 0.0), P, scan, collides=lambda pose: False)
    # from (0, 0.5) heading +x the goal (10, 0) is 10.01 m away, slightly to the right
    assert f.samples.distance_m[0] == pytest.approx(math.hypot(10.0, 0.5))
    assert f.samples.bearing_rad[0] == pytest.approx(-math.atan2(0.5, 10.0))


def test_a_shift_into_an_obstacle_gives_no_frame_and_no_scan():
    s = _drive()
    scan, scanned = _scan_recorder()
    f = lateral_frames(s, 0.5, (10.0, 0.0), P, scan, collides=lambda pose: pose[0] > 1.0)
    assert f.valid.tolist() == [True, False, False, False]
    assert len(scanned) == 1


def test_augment_puts_valid_lateral_frames_after_each_decisions_corrective_ones():
    s = _drive()
    scan, _ = _scan_recorder()
    left = lateral_frames(s, 1.0, (10.0, 0.0), P, scan, collides=lambda pose: False)
    right = lateral_frames(s, -1.0, (10.0, 0.0), P, scan, collides=lambda pose: pose[0] > 3.0)
    t = augment_episode(s, P, stack_size=2, bearing_bins=20, lateral=(left, right))
    assert t.frame_type.tolist() == [0, 1, 2, LEFT, RIGHT, 0, 1, 2, LEFT, RIGHT,
                                     0, 1, 2, LEFT, 0, 1, 2]
    assert t.decision_index.tolist() == [0] * 5 + [1] * 5 + [2] * 4 + [3] * 3
    row = 8  # decision 1, shifted left: its own scan on top of decision 0's main frame
    assert t.action[row] == 3
    assert t.lidar_stack[row, 0].tolist() == [7.0] * 72
    assert t.lidar_stack[row, 1].tolist() == s.lidar_m[0].tolist()
    np.testing.assert_allclose(t.pose_xyyaw[row], [2.0, 1.0, 0.0])
    plain = augment_episode(s, P, stack_size=2, bearing_bins=20)
    main_rows = np.flatnonzero(t.frame_type < 3)
    for name in ("lidar_stack", "action", "frame_type", "pose_xyyaw"):
        np.testing.assert_array_equal(getattr(t, name)[main_rows], getattr(plain, name))
