"""The scripted human stand-in: a person with a joystick who gives target-labelled objects a
wide berth as they come into view.

Used when nobody can drive (``ingest.source: scripted``). It models an operator, not a planner
and not the learner: it commands ``(v, omega)`` at the control rate, continuously.

Operator model (``ingest.scripted`` params):

1. **Route**: the route the person would drive anyway, the global plan on the ordinary costmap
   from the task start to its goal (no band around targets, so the route decides on which side
   each obstacle is passed).
2. **Berth, as targets come into view** (:mod:`bcnav_pipeline.demos.berth`): a target-labelled
   obstacle is noticed once part of it is within the semantic cameras' range
   (``sim.semantic.max_range_m``) in an unobstructed line of sight; the operator checks every
   :data:`LOOK_EVERY_S`. From then on the rest of the route bends away from it, on the side the
   route already passes, to keep at least the demo's berth from it (``clearance_m`` plus a
   per-demo extra drawn from ``[0, berth_spread_m]``), easing in and out at ``bend_slope``
   metres of sideways shift per metre of route, never closer than ``ordinary_clearance_m`` to an
   ordinary obstacle because of the bend. Unlabelled obstacles get the route's ordinary
   clearance, nothing more.
3. **Steering** (pure pursuit): aim at the route point ``lookahead_m`` ahead of the nearest route
   point (progress never goes back), shifted sideways by the operator's own line (a per-demo
   offset of std ``lateral_bias_m``) and wander (AR(1), std ``lateral_wander_m``, correlation
   time ``wander_correlation_s``), both fading out near the goal and dropped wherever they
   would bring the aim inside the ordinary clearance or a noticed target's berth;
   heading error ``alpha = wrap(bearing_to_aim - yaw + heading_noise)``, curvature
   ``2 sin(alpha) / L``; slower in sharp turns (``v = v_cruise * max(cos(alpha), 0)``, turning on
   the spot beyond 90 deg) and on the final approach.
4. **Operator variability**: each demo draws its own cruise speed (``speed_mps`` +- a normal of
   std ``speed_spread_mps``), sideways line, extra berth and reaction lag (``reaction_lag_s`` plus up to
   ``reaction_lag_spread_s``); within a demo the speed jitters (AR(1), std
   ``speed_jitter_mps``) and so does the heading (``heading_jitter_rad``); a command decided at
   time t is applied at t + the reaction lag.
5. Limits: the robot's speed, yaw-rate and acceleration limits.

The demonstration ends within ``goal_tolerance_m`` of the goal. A collision or running out of
time (``max_duration_s``) fails the attempt; :func:`scripted_demo` then retries with the next
seed (``max_attempts``). The result is a :class:`Recording` in the pose-log form of a real
recording (source ``scripted``). The simulator is anything with ``set_pose / pose / step``.
"""

from __future__ import annotations

import collections
import logging
import math
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from bcnav_pipeline.config import RobotParams, ScriptedHumanParams
from bcnav_pipeline.demos.berth import (
    ROUTE_SPACING_M,
    Keep,
    Lookout,
    bend_route,
    keep_clear,
    nearer_than_allowed,
)
from bcnav_pipeline.demos.recording import Recording, recording_from_arrays
from bcnav_pipeline.features import wrap_angle_rad
from bcnav_pipeline.worlds.geometry import distance_to_obstacles_m, obstacle_groups
from bcnav_pipeline.worlds.model import Obstacle, Task, World

logger = logging.getLogger(__name__)

#: Correlation time of the speed and heading jitter [s].
NOISE_CORRELATION_S = 2.0
#: How often the operator looks around for targets [s].
LOOK_EVERY_S = 0.5
#: The operator aims this much wider than the clearance they keep, so that cutting a curve
#: (pure pursuit does) does not take them inside it [m].
CURVE_MARGIN_M = 0.2
#: How far along the route the operator looks for the point nearest to them [m].
NEAREST_WINDOW_M = 4.0
#: Within this distance of the goal the sideways wander fades out: the operator homes in [m].
HOMING_DISTANCE_M = 2.0


class DriveSim(Protocol):
    """What the stand-in needs from :class:`bcnav_pipeline.sim.Simulation`."""

    def set_pose(self, x_m: float, y_m: float, yaw_rad: float) -> Any: ...
    @property
    def pose(self) -> Any: ...
    def step(self, v_mps: float, omega_radps: float) -> Any: ...


class Router(Protocol):
    """A global planner: ``plan(start_xy, goal_xy) -> (N, 2)`` route points [m]."""

    def plan(self, start_xy_m: np.ndarray, goal_xy_m: np.ndarray) -> np.ndarray: ...


class ScriptedDemoError(RuntimeError):
    """Every attempt of a scripted demonstration failed (collision, timeout or no route)."""


@dataclass(frozen=True)
class DriveOutcome:
    """One attempt: the recorded samples and how it ended."""

    t_s: np.ndarray
    poses_xyyaw: np.ndarray
    v_mps: np.ndarray
    omega_radps: np.ndarray
    outcome: str  # "success", "collision", "timeout"
    berth_m: float


@dataclass(frozen=True)
class OperatorStyle:
    """How the operator drives one demonstration (module docstring, item 4)."""

    cruise_mps: float
    berth_m: float
    reaction_lag_s: float
    lateral_bias_m: float

    @classmethod
    def draw(cls, params: ScriptedHumanParams, robot: RobotParams, rng: np.random.Generator
             ) -> OperatorStyle:
        cruise = params.speed_mps + (rng.normal(0.0, params.speed_spread_mps)
                                     if params.speed_spread_mps > 0 else 0.0)
        return cls(
            cruise_mps=float(np.clip(cruise, 0.5 * params.speed_mps, robot.max_speed_mps)),
            berth_m=params.clearance_m + float(rng.uniform(0.0, params.berth_spread_m)),
            reaction_lag_s=params.reaction_lag_s + float(rng.uniform(0.0, params.reaction_lag_spread_s)),
            lateral_bias_m=float(rng.normal(0.0, params.lateral_bias_m)) if params.lateral_bias_m > 0
            else 0.0,
        )


def pose_of(value: Any) -> np.ndarray:
    """(3,) pose from a pose array, an object with x_m/y_m/yaw_rad, a StepResult or a
    ``(pose, collided)`` tuple."""
    if hasattr(value, "yaw_rad"):
        return np.array([value.x_m, value.y_m, value.yaw_rad], dtype=np.float64)
    if hasattr(value, "pose"):
        return pose_of(value.pose)
    if isinstance(value, tuple) and len(value) == 2:  # (pose, collided)
        return pose_of(value[0])
    return np.asarray(value, dtype=np.float64).reshape(3)


def collided_of(result: Any) -> bool:
    """The collision flag of a StepResult or a ``(pose, collided)`` tuple."""
    if hasattr(result, "collided"):
        return bool(result.collided)
    return bool(result[1])


class _Ar1:
    """Zero-mean AR(1) noise with stationary std ``std`` and correlation time ``tau_s``."""

    def __init__(self, rng: np.random.Generator, std: float, dt_s: float, tau_s: float) -> None:
        self.rng, self.std = rng, std
        self.a = math.exp(-dt_s / tau_s)
        self.value = rng.normal(0.0, std) if std > 0 else 0.0

    def step(self) -> float:
        if self.std <= 0:
            return 0.0
        self.value = self.a * self.value + math.sqrt(1 - self.a**2) * self.rng.normal(0.0, self.std)
        return self.value


def _aim_point(route: np.ndarray, progress: int, xy: np.ndarray, lookahead_m: float
               ) -> tuple[int, int]:
    """(index of the aim point, new progress) on ``route`` (points ROUTE_SPACING_M apart)."""
    window = route[progress:progress + 1 + round(NEAREST_WINDOW_M / ROUTE_SPACING_M)]
    nearest = progress + int(np.argmin(np.hypot(*(window - xy).T)))
    far = np.flatnonzero(np.hypot(*(route[nearest:] - xy).T) >= lookahead_m)
    return (nearest + int(far[0]) if len(far) else len(route) - 1), nearest


def _sideways_left(route: np.ndarray, i: int) -> np.ndarray:
    a, b = route[max(i - 1, 0)], route[min(i + 1, len(route) - 1)]
    d = b - a
    n = math.hypot(*d)
    return np.array([-d[1], d[0]]) / n if n > 0 else np.zeros(2)


class _Operator:
    """The operator's picture of the task: the route (bent around noticed targets), what they
    have noticed, and where they aim."""

    def __init__(self, route: np.ndarray, world: World, params: ScriptedHumanParams,
                 style: OperatorStyle, view_range_m: float) -> None:
        self.params = params
        self.berth_m = style.berth_m + CURVE_MARGIN_M
        self.ordinary_m = params.ordinary_clearance_m + CURVE_MARGIN_M
        self.targets = world.target_obstacles()
        # targets too close together to keep a berth from each by passing between them
        self.clusters = obstacle_groups(self.targets, 2.0 * params.clearance_m)
        self.ordinary = tuple(o for o in world.obstacles if o.label not in world.target_labels)
        self.route = keep_clear(route, self.ordinary, self.ordinary_m)
        self.progress = 0
        self.lookout = Lookout(world, self.clusters, view_range_m)
        self.noticed: list[Obstacle] = []

    def _keep(self) -> Keep:
        """What the operator's aim stays clear of: ordinary obstacles, noticed targets' berth."""
        return [(self.ordinary, self.ordinary_m), (tuple(self.noticed), self.berth_m)]

    def look(self, xy: np.ndarray) -> None:
        new = self.lookout.look(xy)
        if not new:
            return
        route = self.route[self.progress:]
        # the groups just noticed, one at a time in the order the route passes them; the route
        # keeps the berth of every other target
        order = np.argsort([int(np.argmin(distance_to_obstacles_m(route, g))) for g in new],
                           kind="stable")
        for group in (new[i] for i in order):
            others = tuple(t for t in self.targets if t not in group)
            keep = [(self.ordinary, self.ordinary_m), (others, self.berth_m)]
            route = bend_route(route, group, self.berth_m, keep, self.params.bend_slope)
            self.noticed += group
        self.route, self.progress = route, 0

    def aim(self, xy: np.ndarray, wander_m: float) -> np.ndarray:
        i, self.progress = _aim_point(self.route, self.progress, xy, self.params.lookahead_m)
        on_route = self.route[i]
        aim = on_route + wander_m * _sideways_left(self.route, i)
        return on_route if nearer_than_allowed(aim, on_route, self._keep()) else aim


def drive_route(
    sim: DriveSim,
    route_xy_m: np.ndarray,
    start: tuple[float, float, float],
    goal_xy_m: tuple[float, float],
    world: World,
    params: ScriptedHumanParams,
    robot: RobotParams,
    control_rate_hz: float,
    view_range_m: float,
    rng: np.random.Generator,
) -> DriveOutcome:
    """Drive one attempt from ``start`` along ``route_xy_m`` (module docstring, items 2-5)."""
    dt = 1.0 / control_rate_hz
    goal = np.asarray(goal_xy_m, dtype=np.float64)
    style = OperatorStyle.draw(params, robot, rng)
    operator = _Operator(route_xy_m, world, params, style, view_range_m)
    sim.set_pose(*start)
    pose = pose_of(sim.pose)
    speed_noise = _Ar1(rng, params.speed_jitter_mps, dt, NOISE_CORRELATION_S)
    heading_noise = _Ar1(rng, params.heading_jitter_rad, dt, NOISE_CORRELATION_S)
    wander = _Ar1(rng, params.lateral_wander_m, dt, params.wander_correlation_s)
    look_every = max(1, round(LOOK_EVERY_S * control_rate_hz))
    pending: collections.deque[tuple[float, float]] = collections.deque(
        [(0.0, 0.0)] * round(style.reaction_lag_s * control_rate_hz)
    )
    v_now = omega_now = 0.0
    ts, poses, vs, omegas = [], [], [], []
    outcome = "timeout"
    for k in range(math.ceil(params.max_duration_s * control_rate_hz)):
        goal_dist = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        if goal_dist <= params.goal_tolerance_m:
            outcome = "success"
            break
        if k % look_every == 0:
            operator.look(pose[:2])
        sideways_m = (style.lateral_bias_m + wander.step()) * min(1.0, goal_dist / HOMING_DISTANCE_M)
        aim = operator.aim(pose[:2], sideways_m)
        alpha = float(wrap_angle_rad(
            math.atan2(aim[1] - pose[1], aim[0] - pose[0]) - pose[2] + heading_noise.step()
        ))
        v_want = max(style.cruise_mps + speed_noise.step(), 0.05) * max(math.cos(alpha), 0.0)
        v_want = min(v_want, max(0.15, 0.8 * goal_dist))  # slow down on the final approach
        omega_want = (2.0 * v_want * math.sin(alpha) / params.lookahead_m if abs(alpha) < math.pi / 2
                      else math.copysign(robot.max_yaw_rate_radps * 0.6, alpha))
        if abs(alpha) >= math.pi / 2:
            v_want = 0.0
        pending.append((v_want, omega_want))
        v_cmd, omega_cmd = pending.popleft()
        v_now += float(np.clip(v_cmd - v_now, -robot.max_accel_mps2 * dt, robot.max_accel_mps2 * dt))
        omega_now += float(np.clip(omega_cmd - omega_now, -robot.max_yaw_accel_radps2 * dt,
                                   robot.max_yaw_accel_radps2 * dt))
        v_now = float(np.clip(v_now, -robot.max_reverse_speed_mps, robot.max_speed_mps))
        omega_now = float(np.clip(omega_now, -robot.max_yaw_rate_radps, robot.max_yaw_rate_radps))
        ts.append(k * dt)
        poses.append(pose)
        vs.append(v_now)
        omegas.append(omega_now)
        result = sim.step(v_now, omega_now)
        pose = pose_of(result)
        if collided_of(result):
            outcome = "collision"
            break
    ts.append(len(ts) * dt)
    poses.append(pose)
    vs.append(0.0)
    omegas.append(0.0)
    return DriveOutcome(np.asarray(ts), np.asarray(poses), np.asarray(vs), np.asarray(omegas),
                        outcome, style.berth_m)


def scripted_demo(
    sim: DriveSim,
    router: Router,
    world: World,
    task_id: str,
    params: ScriptedHumanParams,
    robot: RobotParams,
    control_rate_hz: float,
    view_range_m: float,
    seed: int,
) -> Recording:
    """One scripted demonstration of task ``task_id`` of ``world`` (module docstring) as a
    :class:`Recording`.

    Attempt a uses seed ``seed + a`` (a = 0 .. max_attempts-1); the seed that succeeded is the
    recording's seed. Raises :class:`ScriptedDemoError` when no attempt succeeds.
    """
    task: Task = world.tasks[task_id]
    start = (*task.start_xy_m, task.start_yaw_rad)
    route = router.plan(np.asarray(task.start_xy_m), np.asarray(task.goal_xy_m))
    outcomes = []
    for attempt in range(params.max_attempts):
        rng = np.random.default_rng(seed + attempt)
        drive = drive_route(sim, route, start, task.goal_xy_m, world, params, robot,
                            control_rate_hz, view_range_m, rng)
        outcomes.append(drive.outcome)
        if drive.outcome == "success":
            return recording_from_arrays(
                drive.t_s, drive.poses_xyyaw, world=world.name, task_id=task_id,
                source="scripted", origin=f"scripted:{world.name}/{task_id}/seed{seed + attempt}",
                v_mps=drive.v_mps, omega_radps=drive.omega_radps, seed=seed + attempt,
                extra={"attempts": attempt + 1, "berth_m": round(drive.berth_m, 6)},
            )
        logger.debug("scripted %s/%s seed %d: %s", world.name, task_id, seed + attempt,
                     drive.outcome)
    raise ScriptedDemoError(
        f"scripted demo of {world.name}/{task_id} failed in every attempt "
        f"(seeds {seed}..{seed + params.max_attempts - 1}: {', '.join(outcomes)})"
    )
