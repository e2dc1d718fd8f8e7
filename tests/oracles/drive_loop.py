"""One waypoint's drive as a plain Python loop: the reference of
:func:`bcnav_pipeline.nav.drive.drive_to_waypoint` (with ``ReferenceDWAPlanner`` and
``reference_step`` it uses no compiled code at all)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

BLOCKED_PATIENCE_TICKS = 5
PROGRESS_M = 0.05
PASS_RADIUS_M = 0.5


def reference_drive(
    planner: Any,
    waypoint_xy_m: np.ndarray,
    pose: np.ndarray,
    velocity: tuple[float, float],
    step: Callable[[float, float], tuple[np.ndarray, bool]],
    stop: Callable[[np.ndarray], bool] | None = None,
    pass_through_m: float = 0.0,
) -> tuple[str, np.ndarray, tuple[float, float], list[np.ndarray], list[tuple[float, float]]]:
    """``(outcome, pose, velocity, poses, commands)``: drive with ``planner.command`` until
    the waypoint is reached (or, passing through, left again after coming within
    PASS_RADIUS_M), the robot is blocked BLOCKED_PATIENCE_TICKS ticks in a row or makes no
    PROGRESS_M of progress for ``progress_timeout_s`` (both ``blocked``), ``timeout_s``
    elapses, ``step`` reports a collision, or ``stop(pose)``."""
    pose = np.asarray(pose, dtype=np.float64)
    goal = np.asarray(waypoint_xy_m, dtype=np.float64)[:2]
    max_ticks = math.ceil(planner.params.timeout_s / planner.control_dt_s)
    patience_ticks = math.ceil(planner.params.progress_timeout_s / planner.control_dt_s)
    blocked = 0
    best_m, best_tick = math.inf, 0
    closest_m = math.inf
    poses: list[np.ndarray] = []
    commands: list[tuple[float, float]] = []
    for tick in range(max_ticks):
        if stop is not None and stop(pose):
            return "stopped", pose, velocity, poses, commands
        dist_m = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        if pass_through_m > 0 and closest_m <= PASS_RADIUS_M and dist_m > closest_m + 0.01:
            return "reached", pose, velocity, poses, commands
        closest_m = min(closest_m, dist_m)
        if dist_m < best_m - PROGRESS_M:
            best_m, best_tick = dist_m, tick
        elif tick - best_tick >= patience_ticks:
            return "blocked", pose, velocity, poses, commands
        cmd = planner.command(pose, velocity, waypoint_xy_m, pass_through_m)
        if cmd.status == "reached":
            return "reached", pose, velocity, poses, commands
        if cmd.status == "blocked":
            blocked += 1
            if blocked >= BLOCKED_PATIENCE_TICKS:
                return "blocked", pose, (0.0, 0.0), poses, commands
        else:
            blocked = 0
        pose, collided = step(cmd.v_mps, cmd.omega_radps)
        pose = np.array(pose, dtype=np.float64)
        velocity = (cmd.v_mps, cmd.omega_radps)
        poses.append(pose)
        commands.append(velocity)
        if collided:
            return "collided", pose, velocity, poses, commands
    return "timed_out", pose, velocity, poses, commands
