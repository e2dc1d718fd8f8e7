"""DWA-style local planner for a differential-drive robot (ROS ``dwa_local_planner``-like).

Each control tick :meth:`DWAPlanner.command` samples ``linear_samples x angular_samples``
velocity pairs inside the dynamic window (what the acceleration limits allow within one control
period), rolls each out as a constant-velocity arc for ``sim_time_s``, discards the ones whose
footprint (covering circles, :class:`~bcnav_pipeline.nav.footprint.Footprint`) comes closer to
an obstacle than ``circle_radius + footprint_padding_m``, and picks the lowest score::

    path_distance_bias * |end - waypoint|                 [m]
  + heading_bias       * |heading error at the end|       [rad]
  + obstacle_cost_bias * max costmap cost along the arc   [0..252]

All trajectories are scored at once in numpy (the hot path of generation and evaluation).
:func:`drive_to_waypoint` runs the planner against any ``step(v, omega) -> (pose, collided)``
callback (the simulator) and reports ``reached`` / ``blocked`` / ``timed_out`` / ``collided``
/ ``stopped``. Pure numpy, no I/O, no simulator import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Literal

import numpy as np

from bcnav_pipeline.config import LocalPlannerParams, RobotParams
from bcnav_pipeline.nav.costmap import Costmap
from bcnav_pipeline.nav.footprint import Footprint

Status = Literal["driving", "reached", "blocked"]
Outcome = Literal["reached", "blocked", "timed_out", "collided", "stopped"]

_ROLLOUT_DT_S = 0.1
_STUCK_SPEED = 1e-3


@dataclass(frozen=True)
class LocalCommand:
    """One control decision: velocities to send and the planner's status."""

    v_mps: float
    omega_radps: float
    status: Status


class DWAPlanner:
    """Dynamic-window planner on a fixed costmap (the static world)."""

    def __init__(
        self,
        costmap: Costmap,
        params: LocalPlannerParams,
        robot: RobotParams,
        control_dt_s: float,
    ) -> None:
        self.costmap = costmap
        self.params = params
        self.robot = robot
        self.control_dt_s = control_dt_s
        self.footprint = Footprint.from_robot(robot)
        self.required_clearance_m = self.footprint.circle_radius_m + params.footprint_padding_m
        self._offsets = self.footprint.circle_offsets_m()
        steps = max(1, int(round(params.sim_time_s / _ROLLOUT_DT_S)))
        self._t_s = _ROLLOUT_DT_S * np.arange(1, steps + 1)
        self._lin = np.linspace(0.0, 1.0, params.linear_samples)
        self._ang = np.linspace(-1.0, 1.0, params.angular_samples)

    # -- geometry ---------------------------------------------------------------------------

    def footprint_clearance_m(self, poses: np.ndarray) -> np.ndarray:
        """Smallest covering-circle clearance of poses ``(..., 3)`` [m]."""
        poses = np.asarray(poses, dtype=np.float64)
        x, y, yaw = poses[..., 0:1], poses[..., 1:2], poses[..., 2:3]
        cx = x + np.cos(yaw) * self._offsets
        cy = y + np.sin(yaw) * self._offsets
        return self.costmap.clearance_at(np.stack([cx, cy], axis=-1)).min(axis=-1)

    def is_pose_free(self, pose: np.ndarray) -> bool:
        """True where the footprint at ``pose`` keeps the required clearance."""
        return bool(self.footprint_clearance_m(pose) >= self.required_clearance_m)

    def _window(self, v_mps: float, omega_radps: float) -> tuple[np.ndarray, np.ndarray]:
        r, dt = self.robot, self.control_dt_s
        v_lo = max(-r.max_reverse_speed_mps, v_mps - r.max_accel_mps2 * dt)
        v_hi = min(r.max_speed_mps, v_mps + r.max_accel_mps2 * dt)
        w_lo = max(-r.max_yaw_rate_radps, omega_radps - r.max_yaw_accel_radps2 * dt)
        w_hi = min(r.max_yaw_rate_radps, omega_radps + r.max_yaw_accel_radps2 * dt)
        v = v_lo + (v_hi - v_lo) * self._lin
        w_mid, w_half = (w_lo + w_hi) / 2.0, (w_hi - w_lo) / 2.0
        w = w_mid + w_half * self._ang
        vv, ww = np.meshgrid(v, w, indexing="ij")
        return vv.ravel(), ww.ravel()

    def rollout(self, pose: np.ndarray, v_mps: np.ndarray, omega_radps: np.ndarray) -> np.ndarray:
        """Constant-velocity arcs from ``pose``: shape (S, K, 3) at ``K`` rollout steps."""
        x0, y0, th0 = (float(p) for p in pose)
        v = np.asarray(v_mps, dtype=np.float64)[:, None]
        w = np.asarray(omega_radps, dtype=np.float64)[:, None]
        t = self._t_s[None, :]
        th = th0 + w * t
        straight = np.abs(w) < 1e-6
        w_safe = np.where(straight, 1.0, w)
        x_arc = x0 + v / w_safe * (np.sin(th) - math.sin(th0))
        y_arc = y0 - v / w_safe * (np.cos(th) - math.cos(th0))
        x_lin = x0 + v * t * math.cos(th0)
        y_lin = y0 + v * t * math.sin(th0)
        x = np.where(straight, x_lin, x_arc)
        y = np.where(straight, y_lin, y_arc)
        return np.stack([x, y, th], axis=-1)

    # -- control ----------------------------------------------------------------------------

    def command(
        self, pose: np.ndarray, velocity: tuple[float, float], waypoint_xy_m: np.ndarray
    ) -> LocalCommand:
        """Velocities for this tick towards ``waypoint_xy_m``; ``reached`` within
        ``goal_tolerance_m`` (zero command), ``blocked`` when no admissible motion remains."""
        pose = np.asarray(pose, dtype=np.float64)
        goal = np.asarray(waypoint_xy_m, dtype=np.float64)[:2]
        if math.hypot(goal[0] - pose[0], goal[1] - pose[1]) <= self.params.goal_tolerance_m:
            return LocalCommand(0.0, 0.0, "reached")
        v, w = self._window(*velocity)
        traj = self.rollout(pose, v, w)
        clearance = self.footprint_clearance_m(traj).min(axis=1)
        now_clearance = float(self.footprint_clearance_m(pose))
        # Moves that keep the required clearance are admissible; so, when the robot already
        # brushes an obstacle, are moves that do not bring it any closer (escape).
        threshold = min(self.required_clearance_m, now_clearance - 1e-6)
        admissible = clearance >= threshold
        if not admissible.any():
            return LocalCommand(0.0, 0.0, "blocked")
        p = self.params
        end = traj[:, -1, :]
        to_goal = goal[None, :] - end[:, :2]
        dist_m = np.hypot(to_goal[:, 0], to_goal[:, 1])
        # The closest approach along the arc counts too, so slowing down near the waypoint
        # is not penalised for the overshoot of a constant-velocity rollout.
        along = np.hypot(goal[0] - traj[..., 0], goal[1] - traj[..., 1]).min(axis=1)
        heading_err = np.abs(
            np.arctan2(np.sin(np.arctan2(to_goal[:, 1], to_goal[:, 0]) - end[:, 2]),
                       np.cos(np.arctan2(to_goal[:, 1], to_goal[:, 0]) - end[:, 2]))
        )
        heading_err = np.where(along <= p.goal_tolerance_m, 0.0, heading_err)
        obstacle = self.costmap.cost_at(traj[..., :2]).max(axis=1).astype(np.float64)
        score = (
            p.path_distance_bias * np.minimum(dist_m, along + p.goal_tolerance_m)
            + p.heading_bias * heading_err
            + p.obstacle_cost_bias * obstacle
        )
        score = np.where(admissible, score, np.inf)
        best = int(np.argmin(score))
        if abs(v[best]) < _STUCK_SPEED and abs(w[best]) < _STUCK_SPEED:
            return LocalCommand(0.0, 0.0, "blocked")
        return LocalCommand(float(v[best]), float(w[best]), "driving")


@dataclass(frozen=True)
class FollowResult:
    """How a :func:`drive_to_waypoint` call ended."""

    outcome: Outcome
    pose: np.ndarray
    velocity: tuple[float, float]
    ticks: int


StepFn = Callable[[float, float], tuple[np.ndarray, bool]]


def drive_to_waypoint(
    planner: DWAPlanner,
    waypoint_xy_m: np.ndarray,
    pose: np.ndarray,
    velocity: tuple[float, float],
    step: StepFn,
    stop: Callable[[np.ndarray], bool] | None = None,
    blocked_patience_ticks: int = 5,
) -> FollowResult:
    """Drive with ``planner`` until the waypoint is reached, the robot is blocked for
    ``blocked_patience_ticks`` consecutive ticks, ``timeout_s`` elapses, ``step`` reports a
    collision, or ``stop(pose)`` says so (e.g. the final goal is within tolerance).

    ``step(v, omega)`` applies one control period and returns ``(pose, collided)``; it is where
    the caller records frames. ``velocity`` is the currently executed ``(v, omega)``.
    """
    pose = np.asarray(pose, dtype=np.float64)
    max_ticks = int(math.ceil(planner.params.timeout_s / planner.control_dt_s))
    blocked = 0
    for tick in range(max_ticks):
        if stop is not None and stop(pose):
            return FollowResult("stopped", pose, velocity, tick)
        cmd = planner.command(pose, velocity, waypoint_xy_m)
        if cmd.status == "reached":
            return FollowResult("reached", pose, velocity, tick)
        if cmd.status == "blocked":
            blocked += 1
            if blocked >= blocked_patience_ticks:
                return FollowResult("blocked", pose, (0.0, 0.0), tick)
        else:
            blocked = 0
        pose, collided = step(cmd.v_mps, cmd.omega_radps)
        pose = np.asarray(pose, dtype=np.float64)
        velocity = (cmd.v_mps, cmd.omega_radps)
        if collided:
            return FollowResult("collided", pose, velocity, tick + 1)
    return FollowResult("timed_out", pose, velocity, max_ticks)
