"""The scripted human stand-in (bcnav_pipeline.demos.scripted)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bcnav_pipeline.config import Params, RobotParams, ScriptedHumanParams
from bcnav_pipeline.demos.scripted import ScriptedDemoError, drive_route, scripted_demo
from bcnav_pipeline.worlds.model import Task

ROBOT = RobotParams()


class KinematicSim:
    """Unicycle integration; collides when x exceeds ``wall_x_m``."""

    def __init__(self, dt_s: float = 0.1, wall_x_m: float = math.inf) -> None:
        self.dt_s, self.wall_x_m = dt_s, wall_x_m
        self._pose = np.zeros(3)
        self.commands: list[tuple[float, float]] = []

    def set_pose(self, x_m, y_m, yaw_rad):
        self._pose = np.array([x_m, y_m, yaw_rad], dtype=float)

    @property
    def pose(self):
        return self._pose.copy()

    def step(self, v_mps, omega_radps):
        self.commands.append((v_mps, omega_radps))
        x, y, yaw = self._pose
        self._pose = np.array([x + v_mps * math.cos(yaw) * self.dt_s,
                               y + v_mps * math.sin(yaw) * self.dt_s, yaw + omega_radps * self.dt_s])
        return self._pose.copy(), bool(self._pose[0] > self.wall_x_m)


class LineRouter:
    def plan(self, start_xy_m, goal_xy_m):
        return np.linspace(start_xy_m, goal_xy_m, 50)


def _drive(params: ScriptedHumanParams, seed: int = 0, sim=None, goal=(8.0, 1.0), yaw=0.0):
    sim = sim or KinematicSim()
    route = np.linspace([1.0, 1.0], goal, 60)
    out = drive_route(sim, route, (1.0, 1.0, yaw), goal, params, ROBOT, 10.0,
                      np.random.default_rng(seed))
    return out, sim


def test_drives_continuously_at_the_control_rate_to_the_goal():
    params = ScriptedHumanParams()
    out, _ = _drive(params)
    assert out.outcome == "success"
    np.testing.assert_allclose(np.diff(out.t_s), 0.1)
    assert math.dist(out.poses_xyyaw[-1, :2], (8.0, 1.0)) <= params.goal_tolerance_m
    # Cruising speed near speed_mps, within the jitter (AR(1), std 0.08 m/s).
    cruise = out.v_mps[40:-20]
    assert abs(cruise.mean() - params.speed_mps) < 0.1
    assert cruise.std() > 0.0
    assert out.v_mps.max() <= ROBOT.max_speed_mps
    # Acceleration limits hold while driving; the last sample (at the goal) records the stop.
    assert np.abs(np.diff(out.v_mps[:-1])).max() <= ROBOT.max_accel_mps2 * 0.1 + 1e-9
    assert out.v_mps[-2] < 0.45 and out.v_mps[-1] == 0.0 and len(out.v_mps) == len(out.t_s) == len(out.poses_xyyaw)


def test_reaction_lag_delays_the_first_command():
    _, sim = _drive(ScriptedHumanParams(reaction_lag_s=0.5))
    assert [c[0] for c in sim.commands[:5]] == [0.0] * 5
    assert sim.commands[5][0] > 0.0
    _, sim0 = _drive(ScriptedHumanParams(reaction_lag_s=0.0))
    assert sim0.commands[0][0] > 0.0


def test_turns_toward_the_route_with_positive_omega_for_a_left_goal():
    # Facing +x with the goal straight up (+y, on the left): the first turn is CCW.
    out, sim = _drive(ScriptedHumanParams(reaction_lag_s=0.0), goal=(1.0, 8.0))
    assert out.outcome == "success"
    assert sim.commands[0][1] > 0.0


def test_seeded_noise_is_reproducible_and_seed_dependent():
    a, _ = _drive(ScriptedHumanParams(), seed=3)
    b, _ = _drive(ScriptedHumanParams(), seed=3)
    c, _ = _drive(ScriptedHumanParams(), seed=4)
    np.testing.assert_array_equal(a.poses_xyyaw, b.poses_xyyaw)
    assert len(a.t_s) != len(c.t_s) or not np.array_equal(a.poses_xyyaw, c.poses_xyyaw)


def test_noise_free_operator_drives_a_straight_route_straight():
    params = ScriptedHumanParams(speed_jitter_mps=0.0, heading_jitter_rad=0.0)
    out, _ = _drive(params)
    np.testing.assert_allclose(out.poses_xyyaw[:, 1], 1.0, atol=1e-12)


def test_collision_and_timeout_outcomes():
    out, _ = _drive(ScriptedHumanParams(), sim=KinematicSim(wall_x_m=4.0))
    assert out.outcome == "collision"
    out, _ = _drive(ScriptedHumanParams(max_duration_s=2.0))
    assert out.outcome == "timeout" and len(out.t_s) == 21


def test_scripted_demo_retries_and_then_fails_naming_the_seeds():
    task = Task(kind="human", start_xy_m=(1.0, 1.0), goal_xy_m=(8.0, 1.0))
    params = ScriptedHumanParams(max_attempts=2)
    with pytest.raises(ScriptedDemoError, match=r"w/t1 failed in every attempt \(seeds 7..8: "
                                                r"collision, collision\)"):
        scripted_demo(KinematicSim(wall_x_m=4.0), LineRouter(), "w", "t1", task, params, ROBOT,
                      10.0, seed=7)
    rec = scripted_demo(KinematicSim(), LineRouter(), "w", "t1", task, params, ROBOT, 10.0, 7)
    assert rec.source == "scripted" and rec.seed == 7 and rec.task_id == "t1"
    assert rec.v_mps is not None and len(rec) == len(rec.omega_radps)


def _box_distance_m(obstacle, xy):
    c, s = math.cos(obstacle.yaw_rad), math.sin(obstacle.yaw_rad)
    d = xy - np.asarray(obstacle.center_xy_m)
    local = np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1)
    if obstacle.shape == "cylinder":
        return np.hypot(*d.T) - obstacle.radius_m
    q = np.abs(local) - np.asarray(obstacle.half_extents_xy_m())
    return np.hypot(*np.maximum(q, 0).T) + np.minimum(q.max(axis=1), 0)


def test_stand_in_keeps_a_wide_berth_around_target_objects_in_simple_train():
    pytest.importorskip("pybullet")
    from bcnav_pipeline.demos.jobs import ScriptJob, run_script_job
    from bcnav_pipeline.nav.stack import NavStack
    from bcnav_pipeline.worlds.loader import load_world

    params = Params()
    world = load_world("simple_train")
    task = world.tasks["human_1"]
    rec = run_script_job(ScriptJob("simple_train", "human_1", 0, 0), params)
    xy = np.stack([rec.x_m, rec.y_m], axis=1)
    human_m = min(_box_distance_m(o, xy).min() for o in world.target_obstacles())
    plain = NavStack.build(world, params.nav, params.sim).global_planner.plan(
        np.asarray(task.start_xy_m), np.asarray(task.goal_xy_m))
    planner_m = min(_box_distance_m(o, plain).min() for o in world.target_obstacles())
    assert human_m >= params.ingest.scripted.clearance_m
    assert human_m > planner_m + 0.8
    assert math.dist(xy[-1], task.goal_xy_m) <= params.ingest.scripted.goal_tolerance_m
    assert rec.origin == "simple_train/human_1/demo_00.csv"
