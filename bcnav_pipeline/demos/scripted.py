"""The scripted human stand-in: teleop-style driving with a wide berth around target objects.

Used when nobody can drive (``ingest.source: scripted``). Like a person with a joystick it
commands ``(v, omega)`` at the control rate, continuously, not waypoint by waypoint:

1. **Route**: the global planner on a costmap whose target-labelled obstacles carry an extra
   inflation band of ``scripted.clearance_m`` (the paper's implicit rule: a wide berth around
   objects with the target label), from the task start to its goal.
2. **Steering** (pure pursuit): aim at the route point ``lookahead_m`` ahead of the nearest
   route point (progress along the route never goes back); heading error
   ``alpha = wrap(bearing_to_aim - yaw + heading_noise)``; curvature ``2 sin(alpha) / L``,
   so ``omega = v * 2 sin(alpha) / L``; the operator slows down in sharp turns
   (``v = v_cruise * max(cos(alpha), 0)``, turning on the spot beyond 90 deg) and near the goal.
3. **Operator noise**, seeded: cruise speed ``speed_mps`` plus slowly varying noise of std
   ``speed_jitter_mps`` (AR(1), correlation time ~2 s), heading noise of std
   ``heading_jitter_rad`` (AR(1)), and a reaction lag: the command decided from the pose at
   time t is applied at ``t + reaction_lag_s``.
4. Limits: the robot's speed, yaw rate and acceleration limits.

The demonstration ends within ``goal_tolerance_m`` of the goal. A collision or running out of
time (``max_duration_s``) makes the attempt fail; :func:`scripted_demo` then retries with the
next seed (``max_attempts``). The result is a :class:`Recording` in the pose-log form of a real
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
from bcnav_pipeline.demos.recording import Recording, recording_from_arrays
from bcnav_pipeline.features import wrap_angle_rad
from bcnav_pipeline.worlds.model import Task

logger = logging.getLogger(__name__)

_NOISE_CORRELATION_S = 2.0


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
               ) -> tuple[np.ndarray, int]:
    window = route[progress:]
    nearest = progress + int(np.argmin(np.hypot(*(window - xy).T)))
    ahead = route[nearest:]
    far = np.flatnonzero(np.hypot(*(ahead - xy).T) >= lookahead_m)
    aim = ahead[far[0]] if len(far) else route[-1]
    return np.asarray(aim, dtype=np.float64), nearest


def drive_route(
    sim: DriveSim,
    route_xy_m: np.ndarray,
    start: tuple[float, float, float],
    goal_xy_m: tuple[float, float],
    params: ScriptedHumanParams,
    robot: RobotParams,
    control_rate_hz: float,
    rng: np.random.Generator,
) -> DriveOutcome:
    """Drive one attempt along ``route_xy_m`` (module docstring, steps 2-4)."""
    dt = 1.0 / control_rate_hz
    route = np.asarray(route_xy_m, dtype=np.float64).reshape(-1, 2)
    goal = np.asarray(goal_xy_m, dtype=np.float64)
    sim.set_pose(*start)
    pose = pose_of(sim.pose)
    cruise = float(np.clip(params.speed_mps, 0.05, robot.max_speed_mps))
    speed_noise = _Ar1(rng, params.speed_jitter_mps, dt, _NOISE_CORRELATION_S)
    heading_noise = _Ar1(rng, params.heading_jitter_rad, dt, _NOISE_CORRELATION_S)
    lag_steps = round(params.reaction_lag_s * control_rate_hz)
    pending: collections.deque[tuple[float, float]] = collections.deque(
        [(0.0, 0.0)] * lag_steps
    )
    v_now = omega_now = 0.0
    progress = 0
    ts, poses, vs, omegas = [], [], [], []
    max_steps = math.ceil(params.max_duration_s * control_rate_hz)
    outcome = "timeout"
    for k in range(max_steps):
        goal_dist = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        if goal_dist <= params.goal_tolerance_m:
            outcome = "success"
            break
        aim, progress = _aim_point(route, progress, pose[:2], params.lookahead_m)
        alpha = float(wrap_angle_rad(
            math.atan2(aim[1] - pose[1], aim[0] - pose[0]) - pose[2] + heading_noise.step()
        ))
        v_want = max(cruise + speed_noise.step(), 0.05) * max(math.cos(alpha), 0.0)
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
                        outcome)


def scripted_demo(
    sim: DriveSim,
    router: Router,
    world_name: str,
    task_id: str,
    task: Task,
    params: ScriptedHumanParams,
    robot: RobotParams,
    control_rate_hz: float,
    seed: int,
) -> Recording:
    """One scripted demonstration of ``task`` (module docstring) as a :class:`Recording`.

    Attempt a uses seed ``seed + a`` (a = 0 .. max_attempts-1); the seed that succeeded is the
    recording's seed. Raises :class:`ScriptedDemoError` when no attempt succeeds.
    """
    start = (*task.start_xy_m, task.start_yaw_rad)
    route = router.plan(np.asarray(task.start_xy_m), np.asarray(task.goal_xy_m))
    outcomes = []
    for attempt in range(params.max_attempts):
        rng = np.random.default_rng(seed + attempt)
        drive = drive_route(sim, route, start, task.goal_xy_m, params, robot, control_rate_hz, rng)
        outcomes.append(drive.outcome)
        if drive.outcome == "success":
            return recording_from_arrays(
                drive.t_s, drive.poses_xyyaw, world=world_name, task_id=task_id,
                source="scripted", origin=f"scripted:{world_name}/{task_id}/seed{seed + attempt}",
                v_mps=drive.v_mps, omega_radps=drive.omega_radps, seed=seed + attempt,
                extra={"attempts": attempt + 1},
            )
        logger.debug("scripted %s/%s seed %d: %s", world_name, task_id, seed + attempt,
                     drive.outcome)
    raise ScriptedDemoError(
        f"scripted demo of {world_name}/{task_id} failed in every attempt "
        f"(seeds {seed}..{seed + params.max_attempts - 1}: {', '.join(outcomes)})"
    )
