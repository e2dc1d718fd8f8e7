"""nav/global_planner and nav/local_planner on code-built worlds with an exact unicycle."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bcnav_pipeline.config import CostmapParams, LocalPlannerParams, Params, RobotParams
from bcnav_pipeline.nav import (
    INSCRIBED,
    DWAPlanner,
    GlobalPlanner,
    NoPathError,
    build_costmap,
    drive_to_waypoint,
    lookahead_point,
)
from bcnav_pipeline.nav.global_planner import window_goal_map
from bcnav_pipeline.nav.stack import NavStack
from bcnav_pipeline.worlds.model import Obstacle, SpawnRegion, World

DT_S = 0.1


def make_world(obstacles, size=(10.0, 6.0)) -> World:
    return World(
        name="t", size_xy_m=size, obstacles=tuple(obstacles), target_labels=(), tasks={},
        spawn_regions=(SpawnRegion(min_xy_m=(1, 1), max_xy_m=(9, 5)),),
    )


def wall(name, cx, cy, sx, sy) -> Obstacle:
    return Obstacle(name=name, label="wall", center_xy_m=(cx, cy), size_xy_m=(sx, sy))


# A 10 x 6 m room split by a wall at x = 5 with a 2 m door at the top (y in 4..6 is open).
DOOR_WORLD = make_world([wall("split", 5.0, 2.0, 0.2, 4.0)])


def unicycle(pose, v, w, dt=DT_S):
    x, y, th = pose
    return np.array([x + v * dt * math.cos(th + w * dt / 2),
                     y + v * dt * math.sin(th + w * dt / 2), th + w * dt])


ROBOT = RobotParams()


def rect_hits_obstacle(world: World, pose, robot: RobotParams = ROBOT) -> bool:
    """Exact test: does the robot rectangle at ``pose`` overlap an axis-aligned box?"""
    xs, ys = np.meshgrid(np.linspace(-robot.length_m / 2, robot.length_m / 2, 25),
                         np.linspace(-robot.width_m / 2, robot.width_m / 2, 17))
    c, s = math.cos(pose[2]), math.sin(pose[2])
    px, py = pose[0] + c * xs - s * ys, pose[1] + s * xs + c * ys
    for o in world.obstacles:
        hx, hy = o.half_extents_xy_m()
        if ((abs(px - o.center_xy_m[0]) <= hx) & (abs(py - o.center_xy_m[1]) <= hy)).any():
            return True
    return False


def test_global_plan_goes_through_the_door_and_keeps_out_of_lethal_space():
    cm = build_costmap(DOOR_WORLD, CostmapParams(), RobotParams(), resolution_m=0.1)
    planner = GlobalPlanner(cm, cost_weight=3.0)
    start, goal = np.array([2.0, 1.0]), np.array([8.0, 1.0])
    path = planner.plan(start, goal)
    assert np.hypot(*(path[0] - start)) < 0.1
    np.testing.assert_allclose(path[-1], goal)
    assert (np.hypot(*np.diff(path[:-1], axis=0).T) <= 0.1 * math.sqrt(2) + 1e-9).all()
    assert (cm.cost_at(path[1:-1]) < INSCRIBED).all()
    crossing = path[np.argmin(np.abs(path[:, 0] - 5.0))]
    assert crossing[1] > 4.0  # through the door
    # cached potential: re-planning from elsewhere to the same goal reuses it
    assert planner.cost_to_go(np.array([8.0, 1.5])) < planner.cost_to_go(start)


def test_global_plan_raises_when_the_goal_is_walled_off():
    world = make_world([wall("split", 5.0, 3.0, 0.2, 6.0)])
    planner = GlobalPlanner(build_costmap(world, CostmapParams(), RobotParams(), resolution_m=0.1))
    with pytest.raises(NoPathError, match="no path from"):
        planner.plan(np.array([2.0, 3.0]), np.array([8.0, 3.0]))


def test_min_clearance_closes_gaps_too_narrow_for_the_footprint():
    # two walls leave a 1.0 m gap at y in 2.5..3.5: enough for the inscribed radius only
    world = make_world([wall("lo", 5.0, 1.25, 0.2, 2.5), wall("hi", 5.0, 4.75, 0.2, 2.5)])
    cm = build_costmap(world, CostmapParams(), RobotParams(), resolution_m=0.1)
    start, goal = np.array([2.0, 3.0]), np.array([8.0, 3.0])
    assert len(GlobalPlanner(cm).plan(start, goal)) > 0
    with pytest.raises(NoPathError):
        GlobalPlanner(cm, min_clearance_m=0.5).plan(start, goal)


def test_lookahead_point_is_the_first_plan_point_two_metres_away():
    path = np.column_stack([np.arange(0.0, 5.01, 0.1), np.zeros(51)])
    np.testing.assert_allclose(lookahead_point(path, np.array([0.05, 0.0]), 2.0), [2.1, 0.0])
    np.testing.assert_allclose(lookahead_point(path, np.array([4.0, 0.0]), 2.0), [5.0, 0.0])


def dwa_for(world: World, **local) -> DWAPlanner:
    params = Params()
    cm = build_costmap(world, params.nav.costmap, params.sim.robot)
    return DWAPlanner(cm, LocalPlannerParams(**local), params.sim.robot, DT_S)


def test_dwa_respects_velocity_and_acceleration_limits():
    robot = RobotParams()
    dwa = dwa_for(DOOR_WORLD)
    pose, vel = np.array([1.5, 1.5, 0.0]), (0.0, 0.0)
    top_speed = 0.0
    for _ in range(30):
        cmd = dwa.command(pose, vel, np.array([4.0, 1.5]))
        assert 0.0 <= cmd.v_mps <= robot.max_speed_mps
        assert abs(cmd.omega_radps) <= robot.max_yaw_rate_radps
        assert abs(cmd.v_mps - vel[0]) <= robot.max_accel_mps2 * DT_S + 1e-9
        assert abs(cmd.omega_radps - vel[1]) <= robot.max_yaw_accel_radps2 * DT_S + 1e-9
        vel = (cmd.v_mps, cmd.omega_radps)
        top_speed = max(top_speed, vel[0])
        pose = unicycle(pose, *vel)
    assert top_speed > 0.5  # it sped up towards the waypoint


def run_follow(world, start, waypoint, goal_map=False, **local):
    if goal_map:
        p = Params()
        dwa = NavStack.build(world, p.nav, p.sim).local_planner
    else:
        dwa = dwa_for(world, **local)
    poses = [np.asarray(start, dtype=float)]

    def step(v, w):
        poses.append(unicycle(poses[-1], v, w))
        return poses[-1], rect_hits_obstacle(world, poses[-1])

    result = drive_to_waypoint(dwa, np.asarray(waypoint), poses[0], (0.0, 0.0), step)
    return result, np.array(poses)


def test_dwa_reaches_a_waypoint_behind_the_robot():
    result, poses = run_follow(DOOR_WORLD, [2.0, 2.0, 0.0], [0.8, 3.0])
    assert result.outcome == "reached"
    assert np.hypot(*(poses[-1, :2] - [0.8, 3.0])) <= 0.25
    assert not any(rect_hits_obstacle(DOOR_WORLD, p) for p in poses)


def test_dwa_goes_round_a_corner_with_the_goal_map():
    # waypoint on the other side of the wall's free end (a straight line crosses the wall)
    result, poses = run_follow(DOOR_WORLD, [4.0, 3.2, math.pi / 2], [6.0, 3.2], goal_map=True)
    assert result.outcome == "reached"
    assert poses[:, 1].max() > 4.0  # it went through the door
    assert not any(rect_hits_obstacle(DOOR_WORLD, p) for p in poses)


def test_dwa_reports_blocked_in_front_of_a_wall_and_never_collides():
    world = make_world([wall("w", 5.0, 3.0, 0.2, 6.0)])
    result, poses = run_follow(world, [4.0, 3.0, 0.0], [6.0, 3.0])
    assert result.outcome == "blocked"
    assert not any(rect_hits_obstacle(world, p) for p in poses)


def test_dwa_times_out():
    result, _ = run_follow(DOOR_WORLD, [1.0, 1.0, 0.0], [4.0, 1.0], timeout_s=0.5)
    assert result.outcome == "timed_out" and result.ticks == 5


def test_nav_stack_keeps_the_global_plan_where_the_footprint_fits():
    p = Params()
    stack = NavStack.build(DOOR_WORLD, p.nav, p.sim)
    path = stack.global_planner.plan(np.array([2.0, 1.0]), np.array([8.0, 1.0]))
    clearance = stack.costmap.clearance_at(path[1:-1])
    assert clearance.min() >= stack.local_planner.required_clearance_m


def test_pass_through_waypoint_is_crossed_at_speed():
    p = Params()
    dwa = NavStack.build(DOOR_WORLD, p.nav, p.sim).local_planner
    results = {}
    for beyond_m in (0.0, 1.5):
        dwa.reset()
        poses, speeds = [np.array([1.0, 1.5, 0.0])], []

        def step(v, w, poses=poses, speeds=speeds):
            speeds.append(v)
            poses.append(unicycle(poses[-1], v, w))
            return poses[-1], False

        result = drive_to_waypoint(dwa, np.array([3.0, 1.5]), poses[0], (0.5, 0.0), step,
                                   pass_through_m=beyond_m)
        results[beyond_m] = (result, speeds)
    stop_result, stop_speeds = results[0.0]
    pass_result, pass_speeds = results[1.5]
    assert stop_result.outcome == pass_result.outcome == "reached"
    assert pass_speeds[-1] > 0.8 > stop_speeds[-1]  # no braking for an intermediate waypoint
    assert len(pass_speeds) < len(stop_speeds)


def _scipy_goal_map(window, goal) -> np.ndarray:
    planner = GlobalPlanner(window, cost_weight=3.0)
    planner.set_goal(goal)
    return planner.potential_table


def test_goal_map_equals_the_global_planners_potential_on_the_window():
    """The compiled goal map gives the floats of GlobalPlanner's scipy Dijkstra on
    Costmap.window, snapped goals (inside an obstacle) and goals with nothing traversable near
    them included."""
    world = make_world([wall("split", 5.0, 2.0, 0.2, 4.0), wall("box", 2.5, 4.0, 0.8, 0.8)])
    p = Params()
    goal_costmap = NavStack.build(world, p.nav, p.sim).local_planner.goal_costmap
    rng = np.random.default_rng(0)
    kinds = set()
    for _ in range(120):
        lo = rng.uniform(0.0, 7.0, 2)
        hi = lo + rng.uniform(0.5, 4.0, 2)
        goal = lo + rng.uniform(0.0, 4.0, 2)
        window = goal_costmap.window(lo, hi)
        got = window_goal_map(goal_costmap, lo, hi, goal, 3.0)
        assert got.costmap.origin_xy_m == window.origin_xy_m
        assert got.costmap.cost.shape == window.cost.shape
        np.testing.assert_array_equal(got.potential_table, _scipy_goal_map(window, goal))
        at_goal = got.potential_table[window.flat_index(*np.clip(goal, lo, hi - 1e-9))]
        kinds.add("none" if not np.isfinite(got.potential_table).any()
                  else "goal" if at_goal == 0.0 else "snapped")
    assert kinds == {"none", "goal", "snapped"}


def test_window_goal_map_across_and_off_the_maps_edges():
    """Windows inside, across and off the map's edges and goals in obstacles: the cells and
    floats of Costmap.window and the scipy potential."""
    from bcnav_pipeline.worlds import load_world

    world = load_world("urban_train")
    p = Params()
    costmap = NavStack.build(world, p.nav, p.sim).local_planner.goal_costmap
    rng = np.random.default_rng(7)
    width_m, depth_m = world.size_xy_m
    for _ in range(60):
        pose = rng.uniform([-3.0, -3.0], [width_m + 3.0, depth_m + 3.0])
        goal = pose + rng.normal(0.0, 2.5, 2)
        lo, hi = np.minimum(pose, goal) - 2.0, np.maximum(pose, goal) + 2.0
        window = costmap.window(lo, hi)
        got = window_goal_map(costmap, lo, hi, goal, 3.0)
        assert got.costmap.origin_xy_m == window.origin_xy_m
        assert got.costmap.cost.shape == window.cost.shape
        assert got.potential_table.tobytes() == _scipy_goal_map(window, goal).tobytes()
    with pytest.raises(ValueError, match="not finite"):
        window_goal_map(costmap, np.array([0.0, np.nan]), np.array([5.0, 5.0]),
                        np.array([1.0, 1.0]), 3.0)
