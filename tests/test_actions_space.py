"""The 9-waypoint action space and frame conversions (bcnav_pipeline.actions)."""

import math

import numpy as np
import pytest

from bcnav_pipeline.actions import (
    class_to_robot_waypoint,
    class_to_world_waypoint,
    nearest_class,
    nearest_class_to_angle,
    nearest_class_world,
    robot_point_to_world,
    robot_to_world,
    robot_waypoints,
    rotate_class,
    waypoint_angles_rad,
    world_to_robot,
)
from bcnav_pipeline.config import ActionParams

P = ActionParams()


def test_angles_are_minus_90_to_plus_90_in_22_5_steps():
    angles_deg = np.degrees(waypoint_angles_rad(P))
    np.testing.assert_allclose(angles_deg, np.arange(-90.0, 90.1, 22.5), atol=1e-12)


def test_class_waypoints_in_robot_frame():
    np.testing.assert_allclose(class_to_robot_waypoint(0, P), [0.0, -2.0], atol=1e-12)
    np.testing.assert_allclose(class_to_robot_waypoint(4, P), [2.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(class_to_robot_waypoint(8, P), [0.0, 2.0], atol=1e-12)
    r = 2.0 / math.sqrt(2)
    np.testing.assert_allclose(class_to_robot_waypoint(6, P), [r, r], atol=1e-12)
    assert robot_waypoints(P).shape == (9, 2)
    np.testing.assert_allclose(np.linalg.norm(robot_waypoints(P), axis=1), 2.0)


def test_radius_comes_from_params():
    np.testing.assert_allclose(class_to_robot_waypoint(4, ActionParams(radius_m=3.5)), [3.5, 0])


def test_bad_class_is_rejected():
    with pytest.raises(ValueError, match="outside 0..8"):
        class_to_robot_waypoint(9, P)


def test_world_waypoint_of_a_robot_facing_north():
    pose = np.array([1.0, 2.0, math.pi / 2])
    np.testing.assert_allclose(class_to_world_waypoint(4, pose, P), [1.0, 4.0], atol=1e-12)
    np.testing.assert_allclose(class_to_world_waypoint(0, pose, P), [3.0, 2.0], atol=1e-12)
    np.testing.assert_allclose(class_to_world_waypoint(8, pose, P), [-1.0, 2.0], atol=1e-12)


def test_world_robot_round_trip_single_and_batch():
    pose = np.array([-3.0, 7.5, 2.2])
    pts = np.array([[1.0, 2.0], [-4.0, 0.5], [0.0, 0.0]])
    np.testing.assert_allclose(robot_to_world(world_to_robot(pts, pose), pose), pts, atol=1e-12)
    np.testing.assert_allclose(world_to_robot(pose[:2], pose), [0.0, 0.0], atol=1e-12)
    assert world_to_robot(pts[0], pose).shape == (2,)


def test_frame_changes_are_the_written_out_formulas_in_every_form():
    """No matrix product (BLAS, whose last bits depend on the CPU): the scalar, single-point
    and batch forms give the same floats, and those of the formulas written here."""
    rng = np.random.default_rng(3)
    pts = rng.normal(0.0, 2.0, (500, 2))
    for x, y, yaw in zip(rng.normal(0, 20, 50), rng.normal(0, 20, 50), rng.uniform(-4, 4, 50)):
        pose = np.array([x, y, yaw])
        c, s = math.cos(yaw), math.sin(yaw)
        batch = robot_to_world(pts, pose)
        expected = np.column_stack([pts[:, 0] * c - pts[:, 1] * s + x,
                                    pts[:, 0] * s + pts[:, 1] * c + y])
        assert batch.tobytes() == expected.tobytes()
        for (px, py), row in zip(pts[:20].tolist(), batch[:20]):
            assert robot_point_to_world(px, py, x, y, yaw) == tuple(row.tolist())
            assert robot_to_world(np.array([px, py]), pose).tobytes() == row.tobytes()
        d = pts - (x, y)
        back = np.column_stack([d[:, 0] * c + d[:, 1] * s, d[:, 1] * c - d[:, 0] * s])
        assert world_to_robot(pts, pose).tobytes() == back.tobytes()


def test_nearest_class_exact_and_in_between():
    for cls in range(9):
        assert nearest_class(class_to_robot_waypoint(cls, P) * 0.3, P) == cls
    assert nearest_class(np.array([1.0, 0.1]), P) == 4  # 5.7 deg left
    assert nearest_class(np.array([1.0, -0.3]), P) == 3  # 16.7 deg right
    assert nearest_class(np.array([-1.0, 0.2]), P) == 8  # behind-left -> hard left
    assert nearest_class(np.array([-1.0, -0.2]), P) == 0  # behind-right -> hard right


def test_nearest_class_ties_documented():
    # Half-way between 0 and 22.5 deg: the class nearer to straight ahead wins.
    assert nearest_class_to_angle(math.radians(11.25), P) == 4
    assert nearest_class_to_angle(math.radians(-11.25), P) == 4
    assert nearest_class_to_angle(math.radians(33.75), P) == 5
    assert nearest_class_to_angle(math.radians(-78.75), P) == 1
    # Exactly behind: equidistant from +-90 deg -> class 0 (right).
    assert nearest_class(np.array([-1.0, 0.0]), P) == 0
    # Zero displacement -> ahead.
    assert nearest_class(np.array([0.0, 0.0]), P) == 4


def test_nearest_class_world():
    pose = np.array([5.0, 5.0, math.pi])  # facing west
    assert nearest_class_world(np.array([5.0, 3.0]), pose, P) == 8  # south is on its left
    assert nearest_class_world(np.array([2.0, 5.0]), pose, P) == 4


def test_rotate_class():
    assert rotate_class(4, math.pi / 4, P) == 2  # turned left 45 deg: old ahead is now right
    assert rotate_class(4, -math.pi / 4, P) == 6
    assert rotate_class(1, math.pi / 4, P) == 0  # clamps at the right end
    assert rotate_class(8, -math.pi / 4, P) == 8  # clamps at the left end
