"""demos/planner: the planner demonstrator on a code-built world with a fake simulator."""

from __future__ import annotations

import itertools
import math
from types import SimpleNamespace

import numpy as np
import pytest

from bcnav_pipeline.actions import class_to_world_waypoint, nearest_class_world
from bcnav_pipeline.config import Params
from bcnav_pipeline.constants import (
    ACTION,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_SEMANTIC,
    OBS_STATE,
    WAYPOINT_CLASS,
)
from bcnav_pipeline.demos.planner import choose_class, run_planner_demo, waypoint_is_free
from bcnav_pipeline.nav.sampling import SamplingError, sample_start_goal
from bcnav_pipeline.nav.stack import NavStack
from bcnav_pipeline.worlds.model import Obstacle, SpawnRegion, World

WORLD = World(
    name="door", size_xy_m=(10.0, 6.0),
    obstacles=(
        Obstacle(name="split", label="wall", center_xy_m=(5.0, 2.0), size_xy_m=(0.2, 4.0)),
        Obstacle(name="blue", label="blue_box", center_xy_m=(2.5, 4.5), size_xy_m=(0.6, 0.6)),
    ),
    target_labels=("blue_box",), tasks={},
    spawn_regions=(SpawnRegion(min_xy_m=(1.0, 0.8), max_xy_m=(4.0, 3.0)),
                   SpawnRegion(min_xy_m=(6.0, 0.8), max_xy_m=(9.0, 3.0))),
)


class FakeSim:
    """Exact unicycle; collision = the robot rectangle overlaps a box; constant scans."""

    def __init__(self, world: World, dt_s: float = 0.1) -> None:
        self.world, self.dt_s = world, dt_s
        self._pose = np.zeros(3)
        self.scans = 0

    def set_pose(self, x, y, yaw):
        self._pose = np.array([x, y, yaw], dtype=float)

    @property
    def pose(self):
        return self._pose.copy()

    def collides(self, pose) -> bool:
        xs, ys = np.meshgrid(np.linspace(-0.495, 0.495, 21), np.linspace(-0.335, 0.335, 15))
        c, s = math.cos(pose[2]), math.sin(pose[2])
        px, py = pose[0] + c * xs - s * ys, pose[1] + s * xs + c * ys
        if (px < 0).any() or (py < 0).any() or (px > 10).any() or (py > 6).any():
            return True
        for o in self.world.obstacles:
            hx, hy = o.half_extents_xy_m()
            if ((abs(px - o.center_xy_m[0]) <= hx) & (abs(py - o.center_xy_m[1]) <= hy)).any():
                return True
        return False

    def step(self, v, w):
        x, y, th = self._pose
        mid = th + w * self.dt_s / 2
        self._pose = np.array([x + v * self.dt_s * math.cos(mid),
                               y + v * self.dt_s * math.sin(mid), th + w * self.dt_s])
        return SimpleNamespace(pose=self._pose.copy(), collided=self.collides(self._pose))

    def scan(self, rng=None, pose=None):
        self.scans += 1
        return SimpleNamespace(lidar_m=np.full(72, 10.0), semantic=np.zeros(72))

    def kinematic_model(self):
        return None  # a motion model of its own: the demonstrator drives through step()

    def adopt_pose(self, pose):
        raise AssertionError("only for a kinematic model")


def _stack():
    p = Params()
    return p, NavStack.build(WORLD, p.nav, p.sim)


def test_demo_reaches_the_goal_through_the_door_and_records_every_frame():
    p, stack = _stack()
    sim = FakeSim(WORLD)
    start, goal = (2.0, 1.5, 0.0), (8.0, 1.5)
    result = run_planner_demo(sim, stack, start, goal, p.nav, p.actions)
    assert result.outcome == "success"
    f = result.frames
    n = result.num_frames
    assert n == sim.scans > 20
    assert f[OBS_STATE].shape == (n, 3) and f[OBS_LIDAR].shape == (n, 72)
    assert f[OBS_SEMANTIC].shape == (n, 72) and f[ACTION].shape == (n, 2)
    assert f[WAYPOINT_CLASS].shape == (n, 1) and f[WAYPOINT_CLASS].dtype == np.int64
    np.testing.assert_allclose(f[OBS_STATE][0], start, atol=1e-6)
    # goal features: bearing/distance from the recorded pose
    d = np.hypot(goal[0] - f[OBS_STATE][:, 0], goal[1] - f[OBS_STATE][:, 1])
    np.testing.assert_allclose(f[OBS_GOAL][:, 1], d, rtol=1e-5)
    # it ended within the goal tolerance and never collided
    final = sim.pose
    assert math.hypot(final[0] - goal[0], final[1] - goal[1]) <= p.nav.goal_tolerance_m
    assert f[OBS_STATE][:, 1].max() > 4.0  # went through the door
    # decisions: start at frame 0, increase, one class per decision, velocity limits hold
    dec = result.decision_frames
    assert dec[0] == 0 and all(b > a for a, b in itertools.pairwise(dec))
    bounds = dec + [n]
    for k, (a, b) in enumerate(itertools.pairwise(bounds)):
        assert (f[WAYPOINT_CLASS][a:b, 0] == result.decision_classes[k]).all()
    assert f[ACTION][:, 0].max() <= p.sim.robot.max_speed_mps + 1e-6
    assert np.abs(f[ACTION][:, 1]).max() <= p.sim.robot.max_yaw_rate_radps + 1e-6
    # decisions are ~2 m apart: a 10 m route takes a handful of them
    assert 3 <= len(dec) <= 12


class SteppedSim:
    """A Simulation that hides its kinematic model, so the demonstrator drives through step(),
    and scans (with its own generator) before each step, as a robot scans while driving."""

    def __init__(self, sim, rng: np.random.Generator) -> None:
        self.sim, self.rng, self.scans = sim, rng, []

    def kinematic_model(self):
        return None

    def step(self, v, w):
        self.scans.append(self.sim.scan(rng=self.rng))
        return self.sim.step(v, w)

    def __getattr__(self, name):
        return getattr(self.sim, name)


def test_demo_in_the_simulator_is_the_same_compiled_or_through_step():
    """The compiled drive with the scans taken afterwards records the frames that driving
    through Simulation.step records, and the scans are those taken while driving, bit for bit
    (sensor noise included)."""
    from bcnav_pipeline.sim import Simulation
    from bcnav_pipeline.worlds import load_world

    p = Params()
    world = load_world("simple_train")
    stack = NavStack.build(world, p.nav, p.sim)
    sim_params = p.sim.model_copy(update={"lidar": p.sim.lidar.model_copy(
        update={"noise_std_m": 0.02})})
    frames = 0
    with Simulation(world, sim_params, seed=0) as sim:
        for seed in (3, 4):
            pair = sample_start_goal(stack, np.random.default_rng(seed), 6.0)
            stepped_sim = SteppedSim(sim, np.random.default_rng(seed))
            compiled, stepped = (
                run_planner_demo(driven, stack, pair.start, pair.goal, p.nav, p.actions,
                                 rng=np.random.default_rng(seed))
                for driven in (sim, stepped_sim))
            assert (compiled.outcome, compiled.decision_frames, compiled.decision_classes) == (
                stepped.outcome, stepped.decision_frames, stepped.decision_classes)
            assert compiled.waypoint_outcomes == stepped.waypoint_outcomes
            for key in compiled.frames:
                assert compiled.frames[key].tobytes() == stepped.frames[key].tobytes(), key
            while_driving = np.stack([scan.lidar_m for scan in stepped_sim.scans])
            assert compiled.frames[OBS_LIDAR].tobytes() == while_driving.tobytes()
            frames += compiled.num_frames
    assert frames > 100


def test_choose_class_substitutes_a_waypoint_inside_an_obstacle():
    p, stack = _stack()
    pose = np.array([2.5, 2.5, math.pi / 2])  # facing the blue box, 2 m ahead
    subgoal = np.array([2.5, 5.0])  # straight through the box
    nearest = nearest_class_world(subgoal, pose, p.actions)
    assert nearest == 4
    cls, reported_nearest = choose_class(stack, pose, subgoal, p.actions)
    assert reported_nearest == 4 and cls != 4
    def free(c: int) -> bool:
        return waypoint_is_free(stack, class_to_world_waypoint(c, pose, p.actions))

    assert not free(4) and free(cls)
    assert abs(cls - 4) == min(abs(c - 4) for c in range(9) if free(c))


def test_sampling_and_demo_are_deterministic_per_seed():
    p, stack = _stack()
    runs = []
    for _ in range(2):
        rng = np.random.default_rng(7)
        pair = sample_start_goal(stack, rng, 4.0)
        assert math.dist(pair.start[:2], pair.goal) >= 4.0
        runs.append(run_planner_demo(FakeSim(WORLD), stack, pair.start, pair.goal, p.nav,
                                     p.actions, rng=rng))
    a, b = runs
    assert a.decision_frames == b.decision_frames
    for key in a.frames:
        np.testing.assert_array_equal(a.frames[key], b.frames[key])


def test_demo_fails_within_the_decision_budget_when_the_goal_is_too_far():
    p, stack = _stack()
    nav = p.nav.model_copy(update={"max_decisions": 2})
    result = run_planner_demo(FakeSim(WORLD), stack, (2.0, 1.5, 0.0), (8.0, 1.5), nav, p.actions)
    assert result.outcome == "decision_budget" and not result.success
    assert len(result.decision_frames) == 2


def test_sampler_keeps_clearance_and_reports_an_impossible_request():
    _, stack = _stack()
    rng = np.random.default_rng(0)
    for _ in range(5):
        pair = sample_start_goal(stack, rng, 4.0)
        fp = stack.local_planner.footprint
        assert stack.costmap.clearance_at(np.array(pair.start[:2])) >= fp.circumscribed_radius_m
        assert stack.costmap.clearance_at(np.array(pair.goal)) >= fp.circumscribed_radius_m
    with pytest.raises(SamplingError, match="no start/goal pair at least 50"):
        sample_start_goal(stack, rng, 50.0, max_attempts=20)
