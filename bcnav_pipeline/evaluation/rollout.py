"""One evaluation trial in the simulator (paper §4.1, §4.3).

Waypoint methods (``bc`` and its variants, ``planner``, ``human_route``): at each decision,
scan (with the trial's sensor noise), push the state on the m=2 stack, choose a waypoint class,
and let the DWA local planner drive to it (:func:`run_waypoint_trial`). End-to-end baselines
send ``(v, omega)`` every control tick, the trials of a job in lockstep
(:func:`run_velocity_trials`). Success: within ``success_radius_m`` of the goal. Failure: a
collision, or more than ``max_decisions`` decisions; the baselines get the same simulated time,
``max_decisions * decision_time_s``.

Seeding (:func:`trial_rngs`): the start jitter and the sensor-noise stream of trial k depend only
on (evaluation seed, world, task, k), never on the method, so every method faces the same
starts and noise. The simulator is anything with ``set_pose / pose / step / scan`` (no pybullet
import here).
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bcnav_pipeline.actions import robot_point_to_world, robot_waypoints
from bcnav_pipeline.config import ActionParams, EvaluateParams, FeatureParams
from bcnav_pipeline.evaluation.controllers import VelocityController, WaypointChooser
from bcnav_pipeline.features import State, StateStack, goal_features
from bcnav_pipeline.nav.drive import drive_in
from bcnav_pipeline.nav.stack import NavStack
from bcnav_pipeline.worlds import Task

MAX_START_RESAMPLES = 20


@dataclass(frozen=True)
class RolloutSettings:
    """The evaluation protocol for one trial (from params)."""

    success_radius_m: float
    max_decisions: int
    decision_time_s: float
    lidar_noise_std_m: float
    control_dt_s: float
    actions: ActionParams
    features: FeatureParams

    @classmethod
    def from_params(cls, params: Any) -> RolloutSettings:
        ev: EvaluateParams = params.evaluate
        return cls(
            success_radius_m=ev.success_radius_m,
            max_decisions=ev.max_decisions,
            decision_time_s=ev.decision_time_s,
            lidar_noise_std_m=ev.lidar_noise_std_m,
            control_dt_s=1.0 / params.sim.control_rate_hz,
            actions=params.actions,
            features=params.features,
        )

    @property
    def time_budget_s(self) -> float:
        """The end-to-end baselines' simulated-time budget [s]."""
        return self.max_decisions * self.decision_time_s


@dataclass
class TrialOutcome:
    """What happened in one trial; ``poses`` (T, 3) at the control rate, start included,
    ``commands`` (T-1, 2) the (v, omega) sent."""

    success: bool
    collided: bool
    timed_out: bool
    decision_steps: int
    time_s: float
    poses: np.ndarray
    commands: np.ndarray
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def path_length_m(self) -> float:
        xy = self.poses[:, :2]
        return float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0


def _stable_hash(text: str) -> int:
    return zlib.crc32(text.encode("utf-8"))


def trial_rngs(eval_seed: int, world: str, task_id: str, trial: int
               ) -> tuple[np.random.Generator, np.random.Generator]:
    """(start-jitter rng, sensor-noise rng) of trial ``trial`` of a task; independent of the
    method and the training seed."""
    seq = np.random.SeedSequence([eval_seed, _stable_hash(world), _stable_hash(task_id), trial])
    start_seq, noise_seq = seq.spawn(2)
    return np.random.default_rng(start_seq), np.random.default_rng(noise_seq)


def jittered_start(task: Task, ev: EvaluateParams, rng: np.random.Generator,
                   is_free: Any) -> tuple[float, float, float]:
    """The task's start pose plus Gaussian jitter (``start_jitter_m``, ``start_yaw_jitter_rad``),
    redrawn until ``is_free(pose)``; the nominal start after ``MAX_START_RESAMPLES`` tries."""
    x0, y0 = task.start_xy_m
    for _ in range(MAX_START_RESAMPLES):
        dx, dy = rng.normal(0.0, ev.start_jitter_m, 2) if ev.start_jitter_m > 0 else (0.0, 0.0)
        dyaw = rng.normal(0.0, ev.start_yaw_jitter_rad) if ev.start_yaw_jitter_rad > 0 else 0.0
        pose = (x0 + float(dx), y0 + float(dy), task.start_yaw_rad + float(dyaw))
        if is_free(np.array(pose)):
            return pose
    return (x0, y0, task.start_yaw_rad)


def _pose(sim: Any) -> np.ndarray:
    return np.asarray(sim.pose, dtype=np.float64).reshape(3)


def run_waypoint_trial(
    sim: Any,
    stack: NavStack,
    chooser: WaypointChooser,
    start: tuple[float, float, float],
    goal_xy: np.ndarray,
    settings: RolloutSettings,
    noise_rng: np.random.Generator,
    compiled: bool = True,
) -> TrialOutcome:
    """A trial of a waypoint method: decisions until success, collision or the budget.

    Each waypoint is driven by :func:`bcnav_pipeline.nav.drive.drive_in` (``compiled=False``
    drives the kinematic model through ``sim.step`` too; the trajectory is the same)."""
    goal = np.asarray(goal_xy, dtype=np.float64)
    sim.set_pose(*start)
    pose = _pose(sim)
    # the trajectory in pieces, one per drive
    pose_chunks: list[np.ndarray] = [pose.copy()[None]]
    command_chunks: list[np.ndarray] = []
    states = StateStack.from_params(settings.features)
    chooser.reset()
    # the stack push and the policy in one compiled call, when the chooser has one
    fused = chooser.pushes_and_chooses
    velocity = (0.0, 0.0)
    classes: list[int] = []
    gx, gy, radius_m = float(goal[0]), float(goal[1]), settings.success_radius_m

    def at_goal(p: np.ndarray) -> bool:
        return math.hypot(gx - p[0], gy - p[1]) <= radius_m

    collided = False
    decisions = 0
    # the L robot-frame waypoints once per trial (class_to_world_waypoint rebuilds them per call)
    robot_wps = robot_waypoints(settings.actions).tolist()
    while decisions < settings.max_decisions and not at_goal(pose):
        scan = sim.scan(lidar_noise_std_m=settings.lidar_noise_std_m, rng=noise_rng)
        bearing, distance = goal_features(pose, goal)
        if fused:
            cls = chooser.push_and_choose(states, scan.lidar_m, scan.semantic, bearing, distance)
        else:
            # views of the stack: the chooser reads them at once, nothing keeps them
            stacked = states.push(State(scan.lidar_m, scan.semantic, bearing, distance),
                                  copy=False)
            cls = int(chooser.choose(stacked, pose, goal))
        classes.append(cls)
        decisions += 1
        if not 0 <= cls < len(robot_wps):
            raise ValueError(f"waypoint class {cls} outside 0..{len(robot_wps) - 1}")
        px, py = robot_wps[cls]
        waypoint = np.array(robot_point_to_world(px, py, float(pose[0]), float(pose[1]),
                                                 float(pose[2])))
        result = drive_in(sim, stack.local_planner, waypoint, pose, velocity, stop_xy_m=goal,
                          stop_radius_m=radius_m, compiled=compiled)
        if result.ticks:
            pose_chunks.append(result.poses)
            command_chunks.append(result.commands)
        pose, velocity = result.pose, result.velocity
        if result.outcome == "collided":
            collided = True
            break
    success = not collided and at_goal(pose)
    all_commands = np.concatenate(command_chunks) if command_chunks else np.zeros((0, 2))
    return TrialOutcome(
        success=success, collided=collided, timed_out=not success and not collided,
        decision_steps=decisions, time_s=round(len(all_commands) * settings.control_dt_s, 9),
        poses=np.concatenate(pose_chunks), commands=all_commands, extra={"classes": classes},
    )


def run_velocity_trials(
    sim: Any,
    controller: VelocityController,
    starts: list[tuple[float, float, float]],
    goal_xy: np.ndarray,
    settings: RolloutSettings,
    noise_rngs: list[np.random.Generator],
) -> list[TrialOutcome]:
    """Trials of an end-to-end baseline towards one goal, in lockstep: at every control tick
    each running trial is scanned (with its own noise stream), the controller commands all of
    them in one batch, and each moves one step; a trial stops at success, collision or the
    simulated-time budget. One simulator serves every trial (it takes each one's pose in
    turn), so a batch of more than one trial needs the kinematic motion model, whose pose is
    its whole state. A controller whose ``needs_semantic`` is False (Pfeiffer reads lidar
    and goal only) gets lidar-only scans: the same lidar, a quarter of the rays."""
    if len(starts) != len(noise_rngs):
        raise ValueError("one noise stream per start")
    if len(starts) > 1 and sim.kinematic_model() is None:
        raise ValueError("lockstep trials need the kinematic motion model (one trial at a time otherwise)")
    goal = np.asarray(goal_xy, dtype=np.float64)
    semantic = controller.needs_semantic
    poses, histories = [], []
    for start in starts:
        sim.set_pose(*start)
        poses.append(_pose(sim))
        histories.append([poses[-1].copy()])
    commands: list[list[tuple[float, float]]] = [[] for _ in starts]
    collided = [False] * len(starts)
    running = list(range(len(starts)))
    controller.reset(len(running))
    current = len(starts) - 1  # the trial whose pose the simulator holds

    def hold(trial: int) -> None:
        nonlocal current
        if trial != current:
            sim.adopt_pose(poses[trial])
            current = trial

    def at_goal(pose: np.ndarray) -> bool:
        return math.hypot(goal[0] - pose[0], goal[1] - pose[1]) <= settings.success_radius_m

    def go_on_with(still: list[int]) -> None:
        nonlocal running
        if len(still) != len(running):
            controller.keep(np.array([running.index(trial) for trial in still], dtype=np.int64))
            running = still

    max_ticks = math.ceil(settings.time_budget_s / settings.control_dt_s - 1e-9)
    for _ in range(max_ticks):
        go_on_with([trial for trial in running if not at_goal(poses[trial])])
        if not running:
            break
        scans = []
        for trial in running:
            hold(trial)
            scans.append(sim.scan(lidar_noise_std_m=settings.lidar_noise_std_m,
                                  rng=noise_rngs[trial], semantic=semantic))
        out = controller.commands(
            np.stack([scan.lidar_m for scan in scans]),
            np.stack([scan.semantic for scan in scans]) if semantic else None,
            np.stack([poses[trial] for trial in running]), goal)
        for trial, (v, w) in zip(running, out.tolist(), strict=True):
            hold(trial)
            result = sim.step(v, w)
            poses[trial] = np.array(result.pose, dtype=np.float64)  # a copy: never the sim's
            histories[trial].append(poses[trial])
            commands[trial].append((v, w))
            collided[trial] = bool(result.collided)
        go_on_with([trial for trial in running if not collided[trial]])
    outcomes = []
    for trial in range(len(starts)):
        success = not collided[trial] and at_goal(poses[trial])
        time_s = round(len(commands[trial]) * settings.control_dt_s, 9)
        outcomes.append(TrialOutcome(
            success=success, collided=collided[trial],
            timed_out=not success and not collided[trial],
            decision_steps=math.ceil(time_s / settings.decision_time_s - 1e-9),
            time_s=time_s, poses=np.asarray(histories[trial]),
            commands=np.asarray(commands[trial], dtype=np.float64).reshape(-1, 2),
        ))
    return outcomes
