"""Kinematic and dynamic motion, collision detection and the client lifetime."""

import math

import numpy as np
import pybullet as p
import pytest

from bcnav_pipeline.config import SimParams
from bcnav_pipeline.sim import Simulation, StepResult
from bcnav_pipeline.worlds import World, load_world
from bcnav_pipeline.worlds.geometry import FootprintCollisionChecker


def _room():
    """A 20 x 20 m room with a rotated crate and a lamp post."""
    walls = [
        {"name": "s", "label": "wall", "center_xy_m": [10, 0.1], "size_xy_m": [20, 0.2]},
        {"name": "n", "label": "wall", "center_xy_m": [10, 19.9], "size_xy_m": [20, 0.2]},
        {"name": "w", "label": "wall", "center_xy_m": [0.1, 10], "size_xy_m": [0.2, 20]},
        {"name": "e", "label": "wall", "center_xy_m": [19.9, 10], "size_xy_m": [0.2, 20]},
        {"name": "crate", "label": "crate", "center_xy_m": [12, 12], "size_xy_m": [1.2, 1.2], "yaw_rad": 0.5},
        {
            "name": "lamp",
            "label": "lamp_post",
            "shape": "cylinder",
            "center_xy_m": [6, 14],
            "radius_m": 0.15,
            "height_m": 4.0,
        },
    ]
    return World.model_validate(
        {
            "name": "room",
            "size_xy_m": [20, 20],
            "obstacles": walls,
            "target_labels": ["crate"],
            "tasks": {},
            "spawn_regions": [],
        }
    )


def test_set_pose_and_pose():
    with Simulation(_room(), SimParams()) as sim:
        sim.set_pose(3.0, 4.0, 3 * math.pi / 2)
        np.testing.assert_allclose(sim.pose, [3.0, 4.0, -math.pi / 2])
        assert sim.pose.shape == (3,)


def test_straight_and_arc_integration_is_exact():
    params = SimParams()
    with Simulation(_room(), params) as sim:
        sim.set_pose(5.0, 5.0, 0.0)
        for _ in range(10):  # 1 s at 0.5 m/s
            result = sim.step(0.5, 0.0)
        assert isinstance(result, StepResult) and result.collided is False
        np.testing.assert_allclose(sim.pose, [5.5, 5.0, 0.0], atol=1e-12)
        # A quarter circle of radius 1 m: v = 0.5, omega = 0.5, pi seconds.
        sim.set_pose(5.0, 5.0, 0.0)
        steps = round(math.pi / 0.1)
        dt = math.pi / steps
        params_fast = params.model_copy(update={"control_rate_hz": 1.0 / dt})
    with Simulation(_room(), params_fast) as sim:
        sim.set_pose(5.0, 5.0, 0.0)
        for _ in range(steps):
            sim.step(0.5, 0.5)
        np.testing.assert_allclose(sim.pose, [6.0, 6.0, math.pi / 2], atol=1e-9)


def test_commands_are_clipped_to_robot_limits():
    params = SimParams()
    with Simulation(_room(), params) as sim:
        sim.set_pose(5.0, 5.0, 0.0)
        sim.step(5.0, 0.0)
        assert sim.pose[0] == pytest.approx(5.0 + params.robot.max_speed_mps * 0.1)
        sim.step(-1.0, 0.0)  # no reverse by default
        assert sim.pose[0] == pytest.approx(5.0 + params.robot.max_speed_mps * 0.1)
        sim.step(0.0, 10.0)
        assert sim.pose[2] == pytest.approx(params.robot.max_yaw_rate_radps * 0.1)


def test_driving_into_a_wall_collides_and_stops():
    with Simulation(_room(), SimParams()) as sim:
        sim.set_pose(1.5, 10.0, math.pi)  # facing the west wall (inner face x = 0.2)
        results = [sim.step(1.0, 0.0) for _ in range(20)]
        first = next(i for i, r in enumerate(results) if r.collided)
        # Front of the chassis (0.495 m ahead) reaches the wall after 0.805 m: step 9.
        assert first == 8
        assert all(r.collided for r in results[first:])
        x_stop = results[first].pose[0]
        assert x_stop == pytest.approx(1.5 - 0.8, abs=1e-9)
        assert not sim.in_collision()
        assert sim.in_collision(np.array([0.6, 10.0, math.pi]))


def test_collision_with_rotated_box_and_cylinder():
    with Simulation(_room(), SimParams()) as sim:
        assert sim.in_collision(np.array([12.0, 12.0, 0.0]))  # inside the crate
        assert sim.in_collision(np.array([6.0, 13.6, 0.0]))  # lamp 0.4 m left of centre
        assert not sim.in_collision(np.array([6.0, 13.4, 0.0]))  # 0.6 m: clear (half width 0.335)
        assert sim.in_collision(np.array([5.4, 14.0, 0.0]))  # lamp 0.6 m ahead: front at 0.495
        assert not sim.in_collision(np.array([5.2, 14.0, 0.0]))


def test_geometric_and_pybullet_collision_checks_agree():
    world = load_world("urban_train")
    params = SimParams()
    robot = params.robot
    grown = FootprintCollisionChecker.for_world(world, robot.length_m, robot.width_m, 0.02)
    shrunk = FootprintCollisionChecker.for_world(world, robot.length_m, robot.width_m, -0.02)
    rng = np.random.default_rng(0)
    checked = hits = 0
    with Simulation(world, params) as sim:
        for _ in range(1500):
            pose = np.array([rng.uniform(0, 62), rng.uniform(0, 31), rng.uniform(-math.pi, math.pi)])
            if grown.collides(*pose) != shrunk.collides(*pose):
                continue  # within 2 cm of contact: either answer is right
            geometric = sim.in_collision(pose)
            assert geometric == sim.in_collision(pose, method="pybullet"), pose
            checked += 1
            hits += geometric
    assert checked > 1200 and 200 < hits < checked - 200


def test_unknown_collision_method():
    with Simulation(_room(), SimParams()) as sim, pytest.raises(ValueError, match="geometric"):
        sim.in_collision(method="exact")


def test_context_manager_disconnects():
    with Simulation(_room(), SimParams()) as sim:
        cid = sim.client_id
        assert p.getConnectionInfo(cid)["isConnected"] == 1
    assert p.getConnectionInfo(cid)["isConnected"] == 0
    sim.close()  # idempotent


def test_dynamic_mode_drives_the_husky_urdf():
    params = SimParams(motion_model="dynamic")
    with Simulation(_room(), params) as sim:
        sim.set_pose(5.0, 5.0, 0.0)
        for _ in range(20):  # 2 s at 0.5 m/s
            result = sim.step(0.5, 0.0)
        assert not result.collided
        x, y, yaw = sim.pose
        assert 0.7 < x - 5.0 < 1.1
        assert abs(y - 5.0) < 0.1 and abs(yaw) < 0.1
        yaw0 = yaw
        for _ in range(10):  # turn left in place
            sim.step(0.0, 1.0)
        assert sim.pose[2] - yaw0 > 0.3
        assert sim.scan().lidar_m.shape == (72,)  # rays ignore the Husky's own links


def test_dynamic_mode_detects_wall_contact():
    params = SimParams(motion_model="dynamic")
    with Simulation(_room(), params) as sim:
        sim.set_pose(1.5, 10.0, math.pi)
        collided = [sim.step(1.0, 0.0).collided for _ in range(30)]
        assert any(collided)
        assert sim.pose[0] > 0.45  # the wall stopped it


def test_kinematic_step_matches_the_reference_step() -> None:
    from oracles.kinematics import ReferenceFootprintChecker, reference_step

    world = load_world("urban_train")
    params = SimParams()
    robot = params.robot
    checker = ReferenceFootprintChecker(world.obstacles, robot.length_m, robot.width_m)
    limits = (robot.max_reverse_speed_mps, robot.max_speed_mps, robot.max_yaw_rate_radps)
    rng = np.random.default_rng(1)
    collisions = 0
    with Simulation(world, params) as sim:
        sim.set_pose(10.0, 15.0, 0.3)
        pose = tuple(float(c) for c in sim.pose)
        for k in range(3000):
            v, w = rng.uniform(-0.6, 1.3), rng.uniform(-2.0, 2.0) * (k % 5 != 0)  # straight too
            result = sim.step(v, w)
            pose, collided = reference_step(pose, v, w, sim.dt_s, *limits, checker)
            assert result.pose.tobytes() == np.array(pose).tobytes()
            assert result.collided == collided
            if collided:
                collisions += 1
                sim.set_pose(rng.uniform(2.0, 60.0), rng.uniform(2.0, 29.0), 0.0)
                pose = tuple(float(c) for c in sim.pose)
    assert collisions > 10
