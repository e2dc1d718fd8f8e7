"""evaluation/compiled_drive: one waypoint's drive as one compiled loop gives the Python loop's
trajectory bit for bit (poses, commands, outcomes), and its pieces (the collision test, the goal
map's grid search) match the Python/scipy ones exactly."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bcnav_pipeline.config import Params
from bcnav_pipeline.evaluation import compiled_drive as CD
from bcnav_pipeline.evaluation import controllers as C
from bcnav_pipeline.evaluation import rollout as R
from bcnav_pipeline.nav import local_planner as LP
from bcnav_pipeline.nav.global_planner import GlobalPlanner, goal_map
from bcnav_pipeline.nav.stack import NavStack
from bcnav_pipeline.sim import Simulation
from bcnav_pipeline.worlds import load_world
from bcnav_pipeline.worlds.geometry import FootprintCollisionChecker, checker_arrays

pytestmark = pytest.mark.skipif(not CD.AVAILABLE, reason="numba not installed")

PARAMS = Params()


@pytest.fixture(scope="module")
def urban():
    world = load_world("urban_train")
    stack = NavStack.build(world, PARAMS.nav, PARAMS.sim)
    with Simulation(world, PARAMS.sim, seed=0) as sim:
        yield world, stack, sim


def test_constants_match_drive_to_waypoint() -> None:
    assert CD._PROGRESS_M == LP._PROGRESS_M
    import inspect

    default = inspect.signature(LP.drive_to_waypoint).parameters["blocked_patience_ticks"].default
    assert CD._BLOCKED_PATIENCE_TICKS == default


def test_first_hit_matches_the_checker(urban) -> None:
    world = urban[0]
    checker = FootprintCollisionChecker.for_world(world, 0.99, 0.67)
    arrays = checker_arrays(checker)
    rng = np.random.default_rng(0)
    width, depth = world.size_xy_m
    hits = 0
    for _ in range(20_000):
        x, y, yaw = rng.uniform(-1, width + 1), rng.uniform(-1, depth + 1), rng.uniform(-4, 4)
        expected = checker.collides(x, y, yaw)
        got = CD.first_hit(x, y, yaw, arrays.footprint, arrays.grid_origin, arrays.cell_start,
                           arrays.cell_items, arrays.shapes)
        assert (got >= 0) == expected, (x, y, yaw)
        hits += expected
    assert 1_000 < hits < 19_000  # both outcomes exercised


def test_goal_map_potential_matches_scipy_bit_for_bit(urban) -> None:
    world, stack, _ = urban
    planning = stack.planning_costmap
    rng = np.random.default_rng(1)
    width, depth = world.size_xy_m
    reachable = 0
    for _ in range(60):
        pose = rng.uniform([1, 1], [width - 1, depth - 1])
        goal = pose + rng.normal(0.0, 2.0, 2)
        window = planning.window(np.minimum(pose, goal) - 2, np.maximum(pose, goal) + 2)
        reference = GlobalPlanner(window, cost_weight=3.0)
        compiled = goal_map(window, goal, 3.0)
        reference.set_goal(goal)
        assert np.array_equal(reference.potential_table, compiled.potential_table)
        reachable += int(np.isfinite(compiled.potential_table).sum() > 100)
    assert reachable > 30


def test_potential_only_planner_refuses_to_plan(urban) -> None:
    planner = GlobalPlanner(urban[1].planning_costmap, potential_only=True)
    with pytest.raises(RuntimeError, match="potentials only"):
        planner.plan(np.array([5.0, 5.0]), np.array([8.0, 5.0]))


def _trial(sim, stack, chooser, world, task_id, k, compiled):
    task = world.tasks[task_id]
    settings = R.RolloutSettings.from_params(PARAMS)
    start_rng, noise_rng = R.trial_rngs(0, world.name, task_id, k)
    start = R.jittered_start(task, PARAMS.evaluate, start_rng,
                             lambda pose: stack.local_planner.is_pose_free(pose))
    return R.run_waypoint_trial(sim, stack, chooser, start, np.asarray(task.goal_xy_m),
                                settings, noise_rng, compiled=compiled)


def test_planner_trials_are_identical_to_the_python_loop(urban) -> None:
    world, stack, sim = urban
    chooser = C.PlannerChooser(stack, PARAMS.nav, PARAMS.actions)
    assert CD.supported(sim, stack.local_planner)
    decisions = 0
    for task_id in sorted(world.tasks_of_kind("eval")):
        for k in range(2):
            slow = _trial(sim, stack, chooser, world, task_id, k, compiled=False)
            fast = _trial(sim, stack, chooser, world, task_id, k, compiled=True)
            assert (fast.success, fast.collided, fast.timed_out, fast.decision_steps) == (
                slow.success, slow.collided, slow.timed_out, slow.decision_steps)
            assert fast.extra == slow.extra
            np.testing.assert_array_equal(fast.poses, slow.poses)
            np.testing.assert_array_equal(fast.commands, slow.commands)
            assert np.array_equal(sim.pose, fast.poses[-1])
            decisions += slow.decision_steps
    assert decisions > 20


class Wander:
    """A waypoint chooser that tries every class in turn (blocked and colliding drives too)."""

    def __init__(self) -> None:
        self.n = 0

    def reset(self) -> None:
        self.n = 0

    def choose(self, stacked, pose, goal_xy) -> int:
        self.n += 1
        return (self.n * 5) % 9


def test_wandering_trials_are_identical_to_the_python_loop(urban) -> None:
    world, stack, sim = urban
    outcomes = set()
    for task_id in sorted(world.tasks_of_kind("eval"))[:2]:
        slow = _trial(sim, stack, Wander(), world, task_id, 0, compiled=False)
        fast = _trial(sim, stack, Wander(), world, task_id, 0, compiled=True)
        np.testing.assert_array_equal(fast.poses, slow.poses)
        np.testing.assert_array_equal(fast.commands, slow.commands)
        assert fast.decision_steps == slow.decision_steps
        outcomes.add((slow.collided, slow.timed_out))
    assert outcomes


def test_drive_outcomes_match_drive_to_waypoint(urban) -> None:
    """Every outcome the loop can end with, against drive_to_waypoint with the sim's step."""
    world, stack, sim = urban
    planner = stack.local_planner
    model = sim.kinematic_model()
    rng = np.random.default_rng(2)
    width, depth = world.size_xy_m
    seen = set()
    for case in range(120):
        pose = np.array([rng.uniform(1, width - 1), rng.uniform(1, depth - 1), rng.uniform(-3, 3)])
        if not planner.is_pose_free(pose):
            continue
        ang = pose[2] + rng.uniform(-2.5, 2.5)
        waypoint = pose[:2] + rng.uniform(0.5, 3.0) * np.array([math.cos(ang), math.sin(ang)])
        velocity = (float(rng.uniform(0, 1)), float(rng.uniform(-1, 1)))
        stop_xy = waypoint + rng.normal(0, 0.5, 2) if case % 4 == 0 else None
        recorded = []

        def step(v, w, recorded=recorded):
            result = sim.step(v, w)
            recorded.append((result.pose.copy(), (v, w)))
            return result.pose, result.collided

        stop = None if stop_xy is None else (lambda p, s=stop_xy: math.hypot(
            s[0] - p[0], s[1] - p[1]) <= 0.8)
        planner.reset()
        sim.set_pose(*pose)
        pose = sim.pose
        slow = LP.drive_to_waypoint(planner, waypoint, pose, velocity, step, stop=stop)
        planner.reset()
        fast = CD.drive(planner, model, waypoint, pose, velocity, stop_xy_m=stop_xy,
                        stop_radius_m=0.8)
        assert fast.result.outcome == slow.outcome
        assert fast.result.ticks == slow.ticks == len(recorded)
        assert fast.result.velocity == slow.velocity
        np.testing.assert_array_equal(fast.result.pose, slow.pose)
        np.testing.assert_array_equal(fast.poses, np.array([p for p, _ in recorded]).reshape(-1, 3))
        np.testing.assert_array_equal(fast.commands,
                                      np.array([c for _, c in recorded]).reshape(-1, 2))
        seen.add(slow.outcome)
    assert {"reached", "stopped"} <= seen


def test_dynamic_model_is_not_supported(urban) -> None:
    world, stack, _ = urban
    dynamic = PARAMS.sim.model_copy(update={"motion_model": "dynamic"})
    with Simulation(world, dynamic, seed=0) as sim:
        assert sim.kinematic_model() is None
        assert not CD.supported(sim, stack.local_planner)
