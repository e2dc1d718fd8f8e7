"""Rollout loops, seeding and the bc_masked heuristic on a small synthetic world."""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from eval_factories import synthetic_world

from bcnav_pipeline.actions import class_to_world_waypoint
from bcnav_pipeline.config import Params
from bcnav_pipeline.evaluation import controllers
from bcnav_pipeline.evaluation import rollout
from bcnav_pipeline.features import StateStack
from bcnav_pipeline.nav.stack import NavStack
from bcnav_pipeline.sim import Simulation

PARAMS = Params.model_validate({"evaluate": {"max_decisions": 6, "decision_time_s": 2.0}})


@pytest.fixture(scope="module")
def world():
    return synthetic_world()


@pytest.fixture(scope="module")
def stack(world):
    return NavStack.build(world, PARAMS.nav, PARAMS.sim)


@pytest.fixture()
def sim(world):
    with Simulation(world, PARAMS.sim, seed=0) as s:
        yield s


class Constant:
    needs_semantic = True

    def __init__(self, v: float, w: float) -> None:
        self.v, self.w = v, w

    def reset(self, batch_size: int = 1) -> None:
        pass

    def keep(self, rows) -> None:
        pass

    def commands(self, lidar_m, semantic, poses, goal_xy):
        return np.tile([self.v, self.w], (len(poses), 1))


class SteerFromScan:
    """A controller that reads each row's scan and pose: turns away from the nearer side and
    slows near obstacles, so trials of one job part ways and end differently. Rows never mix."""

    needs_semantic = True

    def reset(self, batch_size: int = 1) -> None:
        self.batch_sizes = [batch_size]

    def keep(self, rows) -> None:
        self.batch_sizes.append(len(rows))

    def commands(self, lidar_m, semantic, poses, goal_xy):
        left, right = lidar_m[:, 1:18].min(axis=1), lidar_m[:, 54:71].min(axis=1)
        bearing = np.arctan2(goal_xy[1] - poses[:, 1], goal_xy[0] - poses[:, 0]) - poses[:, 2]
        bearing = np.arctan2(np.sin(bearing), np.cos(bearing))
        w = np.clip(1.5 * bearing + 0.6 * (left < right) - 0.6 * (right < left) + 0.3 * semantic.mean(axis=1),
                    -1.5, 1.5)
        v = np.clip(0.35 * np.minimum(left, right), 0.1, 1.0)
        return np.stack([v, w], axis=1).astype(np.float64)


SETTINGS = rollout.RolloutSettings.from_params(PARAMS)


def test_trial_rngs_depend_on_trial_not_method() -> None:
    a = [g.random(3) for g in rollout.trial_rngs(0, "w", "eval_0", 4)]
    b = [g.random(3) for g in rollout.trial_rngs(0, "w", "eval_0", 4)]
    c = [g.random(3) for g in rollout.trial_rngs(0, "w", "eval_0", 5)]
    np.testing.assert_array_equal(a[0], b[0])
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0]) and not np.array_equal(a[0], a[1])


def test_jittered_start_is_free_and_falls_back(world, stack) -> None:
    task = world.tasks["eval_0"]
    rng, _ = rollout.trial_rngs(0, world.name, "eval_0", 0)
    pose = rollout.jittered_start(task, PARAMS.evaluate, rng, stack.local_planner.is_pose_free)
    assert stack.local_planner.is_pose_free(np.array(pose))
    assert math.dist(pose[:2], task.start_xy_m) < 5 * PARAMS.evaluate.start_jitter_m
    never = rollout.jittered_start(task, PARAMS.evaluate, rng, lambda p: False)
    assert never == (*task.start_xy_m, task.start_yaw_rad)


def test_velocity_trial_budget_is_simulated_time(world, sim) -> None:
    task = world.tasks["eval_0"]
    start = (*task.start_xy_m, 0.0)
    _, noise = rollout.trial_rngs(0, world.name, "eval_0", 0)
    [out] = rollout.run_velocity_trials(sim, Constant(0.0, 0.0), [start], np.array(task.goal_xy_m),
                                        SETTINGS, [noise])
    assert SETTINGS.time_budget_s == 12.0
    assert out.timed_out and not out.success and not out.collided
    assert out.time_s == pytest.approx(12.0)
    assert len(out.commands) == 120 and out.poses.shape == (121, 3)
    assert out.decision_steps == 6


def test_velocity_trial_collision_ends_the_trial(world, sim) -> None:
    task = world.tasks["eval_0"]
    start = (*task.start_xy_m, math.pi)  # facing the west wall 1.5 m away
    _, noise = rollout.trial_rngs(0, world.name, "eval_0", 0)
    [out] = rollout.run_velocity_trials(sim, Constant(1.0, 0.0), [start], np.array(task.goal_xy_m),
                                        SETTINGS, [noise])
    assert out.collided and not out.success and not out.timed_out
    assert out.time_s < 2.0
    assert out.decision_steps == 1


class Recorder(Constant):
    """A constant controller that records what each scan gave it."""

    def __init__(self, needs_semantic: bool) -> None:
        super().__init__(0.3, 0.1)
        self.needs_semantic = needs_semantic
        self.seen: list[tuple[np.ndarray, np.ndarray | None]] = []

    def commands(self, lidar_m, semantic, poses, goal_xy):
        self.seen.append((lidar_m[0], None if semantic is None else semantic[0]))
        return super().commands(lidar_m, semantic, poses, goal_xy)


def test_velocity_trial_scans_lidar_only_for_controllers_without_semantic(world, sim) -> None:
    task = world.tasks["eval_0"]
    start = (*task.start_xy_m, 0.0)
    runs = {}
    for needs in (True, False):
        _, noise = rollout.trial_rngs(0, world.name, "eval_0", 0)
        controller = Recorder(needs)
        [out] = rollout.run_velocity_trials(sim, controller, [start], np.array(task.goal_xy_m),
                                            SETTINGS, [noise])
        runs[needs] = (out, controller.seen)
    (full, full_seen), (lidar, lidar_seen) = runs[True], runs[False]
    np.testing.assert_array_equal(full.poses, lidar.poses)
    assert all(s is not None for _, s in full_seen) and all(s is None for _, s in lidar_seen)
    for (a, _), (b, _) in zip(full_seen, lidar_seen, strict=True):
        assert a.tobytes() == b.tobytes()  # same lidar, same noise draws


def test_lockstep_velocity_trials_equal_trials_run_one_at_a_time(world, sim) -> None:
    task = world.tasks["eval_0"]
    goal = np.array(task.goal_xy_m)
    starts, noise = [], []
    for k in range(6):
        start_rng, noise_rng = rollout.trial_rngs(0, world.name, "eval_0", k)
        starts.append(rollout.jittered_start(task, PARAMS.evaluate, start_rng, lambda pose: True))
        noise.append(noise_rng)
    starts[4] = (*task.start_xy_m, math.pi)  # towards the west wall: collides early
    starts[5] = (*task.goal_xy_m, 0.0)  # at the goal before the first tick
    controller = SteerFromScan()
    together = rollout.run_velocity_trials(sim, controller, starts, goal, SETTINGS, noise)
    assert controller.batch_sizes[0] == 6 and len(controller.batch_sizes) > 2  # the batch shrank
    alone = [rollout.run_velocity_trials(sim, SteerFromScan(), [start], goal, SETTINGS,
                                         [rollout.trial_rngs(0, world.name, "eval_0", k)[1]])[0]
             for k, start in enumerate(starts)]
    for a, b in zip(together, alone, strict=True):
        assert a.poses.tobytes() == b.poses.tobytes() and a.commands.tobytes() == b.commands.tobytes()
        assert ((a.success, a.collided, a.timed_out, a.time_s)
                == (b.success, b.collided, b.timed_out, b.time_s))
    assert together[4].collided and together[5].success and len(together[5].commands) == 0
    assert len({len(o.commands) for o in together}) > 2  # the trials ended at different ticks


def test_lockstep_velocity_trials_need_the_kinematic_model(world) -> None:
    params = Params.model_validate({"sim": {"motion_model": "dynamic"}})
    task = world.tasks["eval_0"]
    with Simulation(world, params.sim, seed=0) as dynamic:
        with pytest.raises(ValueError, match="kinematic motion model"):
            rollout.run_velocity_trials(dynamic, Constant(0.0, 0.0), [(*task.start_xy_m, 0.0)] * 2,
                                        np.array(task.goal_xy_m), SETTINGS,
                                        [np.random.default_rng(0), np.random.default_rng(1)])


def test_waypoint_trial_planner_reaches_goal(world, sim, stack) -> None:
    task = world.tasks["eval_0"]
    params = Params.model_validate({"evaluate": {"max_decisions": 20}})
    settings = rollout.RolloutSettings.from_params(params)
    _, noise = rollout.trial_rngs(0, world.name, "eval_0", 0)
    chooser = controllers.PlannerChooser(stack, params.nav, params.actions)
    out = rollout.run_waypoint_trial(sim, stack, chooser, (*task.start_xy_m, 0.0),
                               np.array(task.goal_xy_m), settings, noise)
    assert out.success and not out.collided and not out.timed_out
    assert math.dist(out.poses[-1, :2], task.goal_xy_m) <= settings.success_radius_m
    assert 1 <= out.decision_steps <= 20
    assert out.time_s == pytest.approx(len(out.commands) * 0.1)
    assert out.path_length_m >= math.dist(task.start_xy_m, task.goal_xy_m) - 0.8


def test_waypoint_trial_budget_counts_decisions(world, sim, stack) -> None:
    class Backwards:  # always the rightmost waypoint: circles, never reaches the goal
        pushes_and_chooses = False

        def reset(self):
            pass

        def choose(self, stacked, pose, goal):
            return 0

    task = world.tasks["eval_0"]
    _, noise = rollout.trial_rngs(0, world.name, "eval_0", 0)
    out = rollout.run_waypoint_trial(sim, stack, Backwards(), (*task.start_xy_m, 0.0),
                               np.array(task.goal_xy_m), SETTINGS, noise)
    assert not out.success
    assert out.decision_steps == 6 and out.extra["classes"] == [0] * 6
    assert out.timed_out != out.collided


class FakePolicy:
    """Logits preferring class 4 (ahead), then 5, ..."""

    def __init__(self, logits):
        self.logits = torch.tensor([logits], dtype=torch.float32)
        self.processor = self

    def eval_kernel(self):
        return None

    def eval_forward(self, *inputs):
        return self.logits

    def inputs(self, columns):
        return ()


def test_bc_masked_skips_waypoints_inside_inflated_obstacles(world, stack) -> None:
    # Robot 1.2 m in front of the blue box (box spans x 5.25..6.75), facing it: the
    # waypoint straight ahead (class 4, 2 m) lies inside the box.
    pose = np.array([4.05, 5.0, 0.0])
    logits = [0.0, 0.1, 0.2, 0.3, 5.0, 4.0, 0.5, 0.4, 0.3]
    stacked = StateStack().current()
    plain = controllers.PolicyChooser(FakePolicy(logits), stack, PARAMS.actions, masked=False)
    masked = controllers.PolicyChooser(FakePolicy(logits), stack, PARAMS.actions, masked=True)
    assert plain.choose(stacked, pose, np.zeros(2)) == 4
    assert not masked.admissible(4, pose)
    chosen = masked.choose(stacked, pose, np.zeros(2))
    assert chosen != 4 and masked.admissible(chosen, pose)
    wp = class_to_world_waypoint(chosen, pose, PARAMS.actions)
    assert int(stack.costmap.cost_at(wp)) < 253
    assert masked.masked_choices == 1


def test_bc_masked_boxed_in_falls_back_to_the_clearest_waypoint(world, stack) -> None:
    # Near the south-west corner, facing it: every waypoint (2 m, -90..+90 deg) is off the map.
    pose = np.array([1.0, 1.0, -3 * math.pi / 4])
    masked = controllers.PolicyChooser(FakePolicy([0.0] * 4 + [9.0] + [0.0] * 4), stack, PARAMS.actions,
                             masked=True)
    assert not any(masked.admissible(c, pose) for c in range(9))
    chosen = masked.choose(StateStack().current(), pose, np.zeros(2))
    assert 0 <= chosen < 9 and masked.fallback_choices == 1 and masked.masked_choices == 0


def test_the_human_route_chooser_follows_the_route_not_the_plan(world, sim, stack) -> None:
    from eval_factories import synthetic_demos

    from bcnav_pipeline.evaluation import clearance
    from bcnav_pipeline.evaluation.metrics import average_demonstration, trajectory_inverse_mhd

    task = world.tasks["eval_0"]
    route = average_demonstration(synthetic_demos(world, "eval_0"), 200)  # bulges 2.5 m north
    params = Params.model_validate({"evaluate": {"max_decisions": 20}})
    settings = rollout.RolloutSettings.from_params(params)
    paths = {}
    for name, route_xy_m in (("planner", None), ("human_route", route)):
        chooser = controllers.PlannerChooser(stack, params.nav, params.actions,
                                             route_xy_m=route_xy_m)
        _, noise = rollout.trial_rngs(0, world.name, "eval_0", 0)
        out = rollout.run_waypoint_trial(sim, stack, chooser, (*task.start_xy_m, 0.0),
                                         np.array(task.goal_xy_m), settings, noise)
        assert out.success, name
        paths[name] = out.poses[:, :2]
    assert paths["human_route"][:, 1].max() > 7.5 > paths["planner"][:, 1].max() + 0.5
    assert (trajectory_inverse_mhd(paths["human_route"], route, 200)
            > 2 * trajectory_inverse_mhd(paths["planner"], route, 200))
    assert (clearance.path_clearance(world, paths["human_route"]).target_m
            > clearance.path_clearance(world, paths["planner"]).target_m + 0.5)
