"""The scripted human stand-in (bcnav_pipeline.demos.scripted, demos.berth)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bcnav_pipeline.config import Params, RobotParams, ScriptedHumanParams
from bcnav_pipeline.demos.berth import Lookout, bend_route, resample_route
from bcnav_pipeline.demos.scripted import OperatorStyle, ScriptedDemoError, drive_route, scripted_demo
from bcnav_pipeline.evaluation.clearance import passing_side
from bcnav_pipeline.evaluation.metrics import (
    average_demonstration,
    modified_hausdorff_distance_m,
    resample_by_arc_length,
)
from bcnav_pipeline.worlds.geometry import distance_to_obstacles_m
from bcnav_pipeline.worlds.model import Obstacle, SpawnRegion, Task, World

ROBOT = RobotParams()
QUIET = dict(speed_jitter_mps=0.0, heading_jitter_rad=0.0, lateral_wander_m=0.0,
             lateral_bias_m=0.0, speed_spread_mps=0.0, berth_spread_m=0.0,
             reaction_lag_spread_s=0.0)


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


def _world(*boxes: Obstacle, size=(14.0, 8.0)) -> World:
    labels = ("crate",) if any(b.label == "crate" for b in boxes) else ()
    return World(name="w", size_xy_m=size, obstacles=tuple(boxes), target_labels=labels,
                 tasks={"t1": Task(kind="human", start_xy_m=(1.0, 1.0), goal_xy_m=(12.0, 1.0))},
                 spawn_regions=(SpawnRegion(min_xy_m=(0.5, 0.5), max_xy_m=(1.5, 1.5)),))


def _box(label: str, x: float = 6.0, y: float = 2.15, name: str = "box") -> Obstacle:
    # 1 m box whose lower face is 0.65 m above the straight route y = 1 (the planner's clearance)
    return Obstacle(name=name, label=label, center_xy_m=(x, y), size_xy_m=(1.0, 1.0))


EMPTY = _world(_box("barrel", x=13.5, y=7.5))


def _drive(params: ScriptedHumanParams, seed: int = 0, sim=None, goal=(8.0, 1.0), yaw=0.0,
           world=EMPTY, route=None):
    sim = sim or KinematicSim()
    route = np.linspace([1.0, 1.0], goal, 60) if route is None else route
    out = drive_route(sim, route, (1.0, 1.0, yaw), goal, world, params, ROBOT, 10.0, 10.0,
                      np.random.default_rng(seed))
    return out, sim


def test_drives_continuously_at_the_control_rate_to_the_goal():
    params = ScriptedHumanParams()
    out, _ = _drive(params)
    assert out.outcome == "success"
    np.testing.assert_allclose(np.diff(out.t_s), 0.1)
    assert math.dist(out.poses_xyyaw[-1, :2], (8.0, 1.0)) <= params.goal_tolerance_m
    assert out.v_mps.max() <= ROBOT.max_speed_mps
    # Acceleration limits hold while driving; the last sample (at the goal) records the stop.
    assert np.abs(np.diff(out.v_mps[:-1])).max() <= ROBOT.max_accel_mps2 * 0.1 + 1e-9
    assert out.v_mps[-1] == 0.0 and len(out.v_mps) == len(out.t_s) == len(out.poses_xyyaw)


def test_each_demo_draws_its_own_style_within_the_params():
    params = ScriptedHumanParams()
    styles = [OperatorStyle.draw(params, ROBOT, np.random.default_rng(s)) for s in range(40)]
    berths = [s.berth_m for s in styles]
    lags = [s.reaction_lag_s for s in styles]
    assert params.clearance_m <= min(berths) < max(berths) <= params.clearance_m + params.berth_spread_m
    assert params.reaction_lag_s <= min(lags) < max(lags) <= params.reaction_lag_s + params.reaction_lag_spread_s
    assert len({round(s.cruise_mps, 6) for s in styles}) == 40
    assert np.std([s.lateral_bias_m for s in styles]) == pytest.approx(params.lateral_bias_m, rel=0.4)


def test_reaction_lag_delays_the_first_command():
    _, sim = _drive(ScriptedHumanParams(**{**QUIET, "reaction_lag_s": 0.5}))
    assert [c[0] for c in sim.commands[:5]] == [0.0] * 5
    assert sim.commands[5][0] > 0.0
    _, sim0 = _drive(ScriptedHumanParams(**{**QUIET, "reaction_lag_s": 0.0}))
    assert sim0.commands[0][0] > 0.0


def test_turns_toward_the_route_with_positive_omega_for_a_left_goal():
    out, sim = _drive(ScriptedHumanParams(**{**QUIET, "reaction_lag_s": 0.0}), goal=(1.0, 7.0))
    assert out.outcome == "success"
    assert sim.commands[0][1] > 0.0


def test_seeded_noise_is_reproducible_and_seed_dependent():
    a, _ = _drive(ScriptedHumanParams(), seed=3)
    b, _ = _drive(ScriptedHumanParams(), seed=3)
    c, _ = _drive(ScriptedHumanParams(), seed=4)
    np.testing.assert_array_equal(a.poses_xyyaw, b.poses_xyyaw)
    assert len(a.t_s) != len(c.t_s) or not np.array_equal(a.poses_xyyaw, c.poses_xyyaw)


def test_noise_free_operator_drives_a_straight_route_straight():
    out, _ = _drive(ScriptedHumanParams(**QUIET))
    np.testing.assert_allclose(out.poses_xyyaw[:, 1], 1.0, atol=1e-12)


def test_collision_and_timeout_outcomes():
    out, _ = _drive(ScriptedHumanParams(), sim=KinematicSim(wall_x_m=4.0))
    assert out.outcome == "collision"
    out, _ = _drive(ScriptedHumanParams(max_duration_s=2.0))
    assert out.outcome == "timeout" and len(out.t_s) == 21


def _path(out) -> np.ndarray:
    return out.poses_xyyaw[:, :2]


def test_a_target_gets_the_berth_an_identical_unlabelled_box_does_not():
    # no sideways wander or offset: whatever separates the two passes is the label's rule
    params = ScriptedHumanParams(lateral_wander_m=0.0, lateral_bias_m=0.0)
    route = np.linspace([1.0, 1.0], [12.0, 1.0], 120)
    target, plain = _box("crate"), _box("barrel")
    berths, ordinary = [], []
    for seed in range(4):
        near, _ = _drive(params, seed=seed, goal=(12.0, 1.0), world=_world(target), route=route)
        past, _ = _drive(params, seed=seed, goal=(12.0, 1.0), world=_world(plain), route=route)
        assert near.outcome == past.outcome == "success"
        berths.append(distance_to_obstacles_m(_path(near), (target,)).min())
        ordinary.append(distance_to_obstacles_m(_path(past), (plain,)).min())
        assert berths[-1] >= params.clearance_m > ordinary[-1]
        # the route passes below the box: so do both demos (no side flip)
        assert passing_side(_path(near), (target,)) == passing_side(route, (target,)) == 1
        assert passing_side(_path(past), (plain,)) == 1
    assert np.mean(berths) > np.mean(ordinary) + 0.6


def test_a_target_behind_a_wall_is_noticed_only_once_in_view():
    wall = Obstacle(name="wall", label="wall", center_xy_m=(4.0, 3.0), size_xy_m=(0.2, 6.0))
    target = _box("crate", x=8.0, y=2.15)
    world = _world(wall, target)
    lookout = Lookout(world, [(target,)], range_m=10.0)
    assert lookout.look((2.0, 3.0)) == []          # behind the wall
    assert lookout.look((4.0, 7.0)) == [(target,)]  # seen past the end of the wall
    assert lookout.look((5.0, 1.0)) == []           # remembered, not new
    far = Lookout(world, [(target,)], range_m=2.0)
    assert far.look((5.0, 7.5)) == []               # out of range


def test_bend_is_capped_by_ordinary_obstacles_and_keeps_its_ends():
    route = resample_route(np.linspace([1.0, 1.0], [12.0, 1.0], 20))
    target = _box("crate")
    bent = bend_route(route, (target,), 1.7, [((), 0.9)], slope=0.5)
    np.testing.assert_allclose(bent[[0, -1]], route[[0, -1]], atol=1e-9)
    assert distance_to_obstacles_m(bent, (target,)).min() >= 1.7 - 0.01  # resampling chords
    post = Obstacle(name="post", label="barrel", center_xy_m=(6.0, -0.2), size_xy_m=(0.4, 0.4))
    capped = bend_route(route, (target,), 1.7, [((post,), 0.9)], slope=0.5)
    assert distance_to_obstacles_m(capped, (post,)).min() >= 0.9 - 0.02  # resampling chords
    assert distance_to_obstacles_m(capped, (target,)).min() < 1.7


def test_demos_of_one_task_differ_like_an_operator_s():
    params = ScriptedHumanParams()
    route = np.linspace([1.0, 1.0], [12.0, 1.0], 120)
    paths = [_path(_drive(params, seed=s, goal=(12.0, 1.0), world=_world(_box("crate")),
                          route=route)[0]) for s in range(6)]
    average = average_demonstration(paths, 200)
    mhd = [modified_hausdorff_distance_m(resample_by_arc_length(p, 200), average) for p in paths]
    assert np.median(mhd) >= 0.1


def test_scripted_demo_retries_and_then_fails_naming_the_seeds():
    world = _world(_box("barrel", x=13.5, y=7.5))
    params = ScriptedHumanParams(max_attempts=2)
    with pytest.raises(ScriptedDemoError, match=r"w/t1 failed in every attempt \(seeds 7..8: "
                                                r"collision, collision\)"):
        scripted_demo(KinematicSim(wall_x_m=4.0), LineRouter(), world, "t1", params, ROBOT,
                      10.0, 10.0, seed=7)
    rec = scripted_demo(KinematicSim(), LineRouter(), world, "t1", params, ROBOT, 10.0, 10.0, 7)
    assert rec.source == "scripted" and rec.seed == 7 and rec.task_id == "t1"
    assert rec.v_mps is not None and len(rec) == len(rec.omega_radps)
    assert params.clearance_m <= rec.extra["berth_m"] <= params.clearance_m + params.berth_spread_m


def test_stand_in_in_simple_train_keeps_the_berth_and_the_planner_s_side():
    pytest.importorskip("pybullet")
    from bcnav_pipeline.demos.jobs import ScriptJob, run_script_job
    from bcnav_pipeline.nav.stack import NavStack
    from bcnav_pipeline.worlds.loader import load_world

    params = Params()
    world = load_world("simple_train")
    targets = world.target_obstacles()
    task = world.tasks["human_1"]
    plain = NavStack.build(world, params.nav, params.sim).global_planner.plan(
        np.asarray(task.start_xy_m), np.asarray(task.goal_xy_m))
    planner_m = distance_to_obstacles_m(plain, targets).min()
    for k in range(2):
        rec = run_script_job(ScriptJob("simple_train", "human_1", k, k), params)
        xy = np.stack([rec.x_m, rec.y_m], axis=1)
        human_m = distance_to_obstacles_m(xy, targets).min()
        assert human_m >= params.ingest.scripted.clearance_m
        assert human_m >= 2.5 * planner_m
        assert passing_side(xy, targets) == passing_side(plain, targets)
        assert math.dist(xy[-1], task.goal_xy_m) <= params.ingest.scripted.goal_tolerance_m
        assert rec.origin == f"simple_train/human_1/demo_{k:02d}.csv"
