"""nav/drive: one waypoint's compiled drive gives the plain-Python reference loop's trajectory
bit for bit (tests/oracles: the numpy DWA scoring, the Python loop, the Python kinematic step
and collision test), and so do the loop through ``sim.step`` and whole evaluation trials."""

from __future__ import annotations

import math

import numpy as np
import pytest
from oracles.drive_loop import reference_drive
from oracles.dwa_scoring import ReferenceDWAPlanner
from oracles.kinematics import ReferenceFootprintChecker, reference_step

from bcnav_pipeline.config import Params
from bcnav_pipeline.evaluation import controllers, rollout
from bcnav_pipeline.nav.drive import DriveResult, drive_in, drive_to_waypoint
from bcnav_pipeline.nav.stack import NavStack
from bcnav_pipeline.sim import Simulation
from bcnav_pipeline.worlds import load_world

PARAMS = Params()
ROBOT = PARAMS.sim.robot


@pytest.fixture(scope="module")
def urban():
    world = load_world("urban_train")
    stack = NavStack.build(world, PARAMS.nav, PARAMS.sim)
    with Simulation(world, PARAMS.sim, seed=0) as sim:
        yield world, stack, sim


def _reference_checker(world) -> ReferenceFootprintChecker:
    return ReferenceFootprintChecker(world.obstacles, ROBOT.length_m, ROBOT.width_m)


def _reference_step_of(world, dt_s: float):
    checker = _reference_checker(world)
    limits = (dt_s, ROBOT.max_reverse_speed_mps, ROBOT.max_speed_mps, ROBOT.max_yaw_rate_radps)
    state = {}

    def step(v: float, w: float) -> tuple[np.ndarray, bool]:
        pose, collided = reference_step(state["pose"], v, w, *limits, checker)
        state["pose"] = pose
        return np.array(pose), collided

    return state, step


def _random_drive(rng, world, planner):
    width, depth = world.size_xy_m
    while True:
        pose = np.array([rng.uniform(1, width - 1), rng.uniform(1, depth - 1), rng.uniform(-3, 3)])
        if planner.is_pose_free(pose):
            break
    ang = pose[2] + rng.uniform(-2.5, 2.5)
    waypoint = pose[:2] + rng.uniform(0.5, 3.0) * np.array([math.cos(ang), math.sin(ang)])
    velocity = (float(rng.uniform(0, 1)), float(rng.uniform(-1, 1)))
    return pose, waypoint, velocity


def test_drives_match_the_reference_loop(urban) -> None:
    """Every outcome the loop can end with, pass-through waypoints and stop points included,
    compiled and through sim.step, against the reference loop with the reference step."""
    world, stack, sim = urban
    planner = stack.local_planner
    reference = ReferenceDWAPlanner(planner)
    state, step = _reference_step_of(world, sim.dt_s)
    rng = np.random.default_rng(2)
    seen = set()
    for case in range(60):
        pose, waypoint, velocity = _random_drive(rng, world, planner)
        sim.set_pose(*pose)
        pose = sim.pose
        stop_xy = waypoint + rng.normal(0, 0.5, 2) if case % 4 == 0 else None
        through_m = 1.5 if case % 3 == 0 else 0.0
        stop = None if stop_xy is None else (lambda p, s=stop_xy: math.hypot(
            s[0] - p[0], s[1] - p[1]) <= 0.8)
        reference.reset()
        state["pose"] = tuple(float(c) for c in pose)
        outcome, end, end_velocity, poses, commands = reference_drive(
            reference, waypoint, pose, velocity, step, stop=stop, pass_through_m=through_m)
        results: list[DriveResult] = []
        for compiled in (True, False):
            planner.reset()
            sim.adopt_pose(pose)
            results.append(drive_in(sim, planner, waypoint, pose, velocity, stop_xy_m=stop_xy,
                                    stop_radius_m=0.8, pass_through_m=through_m,
                                    compiled=compiled))
            assert sim.pose.tobytes() == results[-1].pose.tobytes()
        for result in results:
            assert (result.outcome, result.velocity) == (outcome, end_velocity), case
            assert result.pose.tobytes() == end.tobytes()
            assert result.poses.tobytes() == np.array(poses).reshape(-1, 3).tobytes()
            assert result.commands.tobytes() == np.array(commands).reshape(-1, 2).tobytes()
        seen.add(outcome)
    assert {"reached", "stopped", "blocked"} <= seen


def _trial(sim, stack, chooser, world, task_id, k=0):
    task = world.tasks[task_id]
    settings = rollout.RolloutSettings.from_params(PARAMS)
    start_rng, noise_rng = rollout.trial_rngs(0, world.name, task_id, k)
    start = rollout.jittered_start(task, PARAMS.evaluate, start_rng,
                                   stack.local_planner.is_pose_free)
    return rollout.run_waypoint_trial(sim, stack, chooser, start, np.asarray(task.goal_xy_m),
                                      settings, noise_rng)


class Wander:
    """A waypoint chooser that tries every class in turn (blocked and colliding drives too)."""

    pushes_and_chooses = False

    def __init__(self) -> None:
        self.n = 0

    def reset(self) -> None:
        self.n = 0

    def choose(self, stacked, pose, goal_xy) -> int:
        self.n += 1
        return (self.n * 5) % 9


def test_trials_match_trials_on_the_reference_drive(urban, monkeypatch) -> None:
    """Planner and wandering trials: the same trajectory when every waypoint is driven by the
    reference loop (reference scoring and step) instead of the compiled drive."""
    world, stack, sim = urban
    choosers = {"planner": controllers.PlannerChooser(stack, PARAMS.nav, PARAMS.actions),
                "wander": Wander()}
    tasks = sorted(world.tasks_of_kind("eval"))
    runs = {}
    for mode in ("compiled", "reference"):
        if mode == "reference":
            reference = ReferenceDWAPlanner(stack.local_planner)
            state, step = _reference_step_of(world, sim.dt_s)

            def drive(sim_, planner, waypoint, pose, velocity, stop_xy_m, stop_radius_m,
                      compiled=True):
                state["pose"] = tuple(float(c) for c in pose)
                outcome, end, end_velocity, poses, commands = reference_drive(
                    reference, waypoint, pose, velocity, step, stop=lambda p: math.hypot(
                        stop_xy_m[0] - p[0], stop_xy_m[1] - p[1]) <= stop_radius_m)
                sim_.set_pose(*end)  # (the next decision scans from there)
                return DriveResult(outcome, end, end_velocity, np.array(poses).reshape(-1, 3),
                                   np.array(commands).reshape(-1, 2))

            monkeypatch.setattr(rollout, "drive_in", drive)
        stack.local_planner.reset()
        runs[mode] = [_trial(sim, stack, chooser, world, task_id)
                      for name, chooser in choosers.items()
                      for task_id in (tasks if name == "planner" else tasks[:1])]
    decisions = 0
    for fast, slow in zip(runs["compiled"], runs["reference"], strict=True):
        assert (fast.success, fast.collided, fast.timed_out, fast.decision_steps) == (
            slow.success, slow.collided, slow.timed_out, slow.decision_steps)
        assert fast.extra == slow.extra
        assert fast.poses.tobytes() == slow.poses.tobytes()
        assert fast.commands.tobytes() == slow.commands.tobytes()
        decisions += slow.decision_steps
    assert decisions > 20


def test_the_dynamic_model_drives_through_sim_step(urban) -> None:
    world, stack, _ = urban
    dynamic = PARAMS.sim.model_copy(update={"motion_model": "dynamic"})
    with Simulation(world, dynamic, seed=0) as sim:
        assert sim.kinematic_model() is None
        planner = stack.local_planner
        task = world.tasks[sorted(world.tasks_of_kind("eval"))[0]]
        sim.set_pose(*task.start_xy_m, task.start_yaw_rad)
        pose = sim.pose
        waypoint = pose[:2] + 1.5 * np.array([math.cos(pose[2]), math.sin(pose[2])])
        planner.reset()
        result = drive_in(sim, planner, waypoint, pose, (0.0, 0.0))
        assert result.outcome == "reached" and result.ticks > 5
        assert result.poses.shape == (result.ticks, 3) and result.commands.shape == (result.ticks, 2)
        assert result.pose.tobytes() == sim.pose.tobytes()
        assert np.hypot(*(result.pose[:2] - waypoint)) <= PARAMS.nav.local.goal_tolerance_m + 0.1


def test_a_drive_with_nothing_to_do_takes_no_step(urban) -> None:
    world, stack, sim = urban
    pose = np.array([10.0, 15.0, 0.0])
    for waypoint, stop_xy in ((pose[:2] + 0.1, None), (pose[:2] + 2.0, pose[:2])):
        result = drive_to_waypoint(stack.local_planner, waypoint, pose, (0.3, 0.1),
                                   sim.kinematic_model(), stop_xy_m=stop_xy, stop_radius_m=0.5)
        assert result.outcome == ("reached" if stop_xy is None else "stopped")
        assert result.ticks == 0 and result.velocity == (0.3, 0.1)
        assert result.pose.tobytes() == pose.tobytes()
