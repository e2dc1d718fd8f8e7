"""One waypoint's drive (DWA local planner + kinematic simulator) as one compiled loop.

A waypoint method's trial spends ~35 control ticks per decision in
:func:`~bcnav_pipeline.nav.local_planner.drive_to_waypoint`; in Python each tick costs ~3x the
DWA kernel itself (the planner's argument packing, the simulator step, the collision test,
recording). :func:`drive_kinematic` runs the whole loop in numba: per tick the DWA scoring
(:func:`bcnav_pipeline.nav.dwa_kernel.score_tick`, the same compiled function the planner
calls), the kinematic step of :meth:`bcnav_pipeline.sim.Simulation.step` and the footprint test
of :class:`bcnav_pipeline.worlds.geometry.FootprintCollisionChecker`, with the same formulas and
Python's ``min``/``max`` tie rules, so trajectories match the Python loop;
``tests/test_evaluate_compiled_drive.py`` checks them trial by trial.

It covers what evaluation uses: the kinematic motion model, a planner with the numba kernel,
no pass-through waypoints, and the success check as the stop condition. :func:`supported`
says whether a (simulator, planner) pair qualifies; the caller falls back to the Python loop
otherwise. The goal map is built before the loop (:meth:`DWAPlanner._ensure_goal_map`, the
pose it depends on is the start pose either way: the Python loop builds it at the first tick
with an admissible arc, and earlier ticks do not move the robot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from bcnav_pipeline.nav import dwa_kernel
from bcnav_pipeline.nav.local_planner import (
    _PROGRESS_M,
    DWAPlanner,
    FollowResult,
)
from bcnav_pipeline.nav.local_planner import BLOCKED_PATIENCE_TICKS as _BLOCKED_PATIENCE_TICKS
from bcnav_pipeline.numba_compat import AVAILABLE, njit
from bcnav_pipeline.sim.kinematic import KinematicModel
from bcnav_pipeline.worlds.geometry import CIRCLE_SHAPE

# outcome codes of drive_kinematic, in the order of FollowResult's names
OUTCOMES = ("stopped", "reached", "blocked", "timed_out", "collided")
_STOPPED, _REACHED, _BLOCKED, _TIMED_OUT, _COLLIDED = range(5)


@njit(cache=True, nogil=True)
def _pymax(a: float, b: float) -> float:
    # Python's max(a, b): the first argument unless the second is strictly greater
    return b if b > a else a  # noqa: FURB136 (max(a, b) in numba may pick the other zero)


@njit(cache=True, nogil=True)
def _pymin(a: float, b: float) -> float:
    return b if b < a else a  # noqa: FURB136


@njit(cache=True, nogil=True)
def first_hit(x: float, y: float, yaw: float, footprint: np.ndarray, grid: np.ndarray,
              cell_start: np.ndarray, cell_items: np.ndarray, shapes: np.ndarray) -> int:
    """:meth:`FootprintCollisionChecker.first_hit` on :class:`CheckerArrays`."""
    a, b, cell_m = footprint[0], footprint[1], footprint[2]
    i = math.floor(x / cell_m) - grid[0]
    j = math.floor(y / cell_m) - grid[1]
    if i < 0 or i >= grid[2] or j < 0 or j >= grid[3]:
        return -1
    cell = i * grid[3] + j
    c1, s1 = math.cos(yaw), math.sin(yaw)
    for n in range(cell_start[cell], cell_start[cell + 1]):
        index = cell_items[n]
        dx, dy = shapes[index, 1] - x, shapes[index, 2] - y
        if shapes[index, 0] == CIRCLE_SHAPE:
            r = shapes[index, 5]
            lx = dx * c1 + dy * s1
            ly = -dx * s1 + dy * c1
            qx = a if lx > a else _pymax(lx, -a)
            qy = b if ly > b else _pymax(ly, -b)
            if (lx - qx) ** 2 + (ly - qy) ** 2 <= r * r:
                return index
            continue
        c2, s2, hx, hy = shapes[index, 3], shapes[index, 4], shapes[index, 5], shapes[index, 6]
        cos_d = abs(c1 * c2 + s1 * s2)
        sin_d = abs(s1 * c2 - c1 * s2)
        if abs(dx * c1 + dy * s1) > a + hx * cos_d + hy * sin_d:
            continue
        if abs(-dx * s1 + dy * c1) > b + hx * sin_d + hy * cos_d:
            continue
        if abs(dx * c2 + dy * s2) > hx + a * cos_d + b * sin_d:
            continue
        if abs(-dx * s2 + dy * c2) > hy + a * sin_d + b * cos_d:
            continue
        return index
    return -1


# Not cached on disk: numba keys a cached function on its own file only, so a cached copy
# would keep an outdated inlined score_tick after dwa_kernel.py changes (compiling costs
# ~1 s once per process; score_tick itself stays cached).
@njit(cache=False, nogil=True)
def drive_kinematic(
    state: np.ndarray, waypoint: np.ndarray, stop: np.ndarray,
    limits: np.ndarray, loop: np.ndarray,
    lin: np.ndarray, ang: np.ndarray, v_buf: np.ndarray, w_buf: np.ndarray, t: np.ndarray,
    off: np.ndarray, clear_tab: np.ndarray, cost_tab: np.ndarray, map_f: np.ndarray,
    map_i: np.ndarray, use_pot: bool, pot_tab: np.ndarray, pot_f: np.ndarray,
    pot_i: np.ndarray, score_f: np.ndarray, score_i: np.ndarray,
    footprint: np.ndarray, grid: np.ndarray, cell_start: np.ndarray, cell_items: np.ndarray,
    shapes: np.ndarray, poses: np.ndarray, commands: np.ndarray,
) -> tuple[int, int, float, float]:
    """Drive from ``state = [x, y, yaw, v, omega]`` to ``waypoint = [x, y]``.

    ``stop = [x, y, radius, active]``: stop when within ``radius`` of ``(x, y)``.
    ``limits``: the simulator's ``[dt, max_reverse, max_speed, max_yaw_rate]``, then the
    planner's ``[dt, max_reverse, max_speed, max_yaw_rate, max_accel, max_yaw_accel]``;
    ``loop``: ``[goal_tolerance_m, max_ticks, patience_ticks]``. The ``map_*``, ``pot_*``,
    ``score_*`` arrays carry :func:`score_tick`'s scalars (see :func:`_planner_arrays`).
    Each step writes its pose into ``poses`` and its command into ``commands``. Returns
    ``(outcome, steps, v, omega)``.
    """
    x, y, yaw, v, w = state[0], state[1], state[2], state[3], state[4]
    gx, gy = waypoint[0], waypoint[1]
    dt, max_rev, max_speed, max_yaw = limits[0], limits[1], limits[2], limits[3]
    p_dt, p_rev, p_speed, p_yaw = limits[4], limits[5], limits[6], limits[7]
    max_accel, max_yaw_accel = limits[8], limits[9]
    tol_m = loop[0]
    max_ticks, patience_ticks = int(loop[1]), int(loop[2])
    blocked = 0
    best_m = np.inf
    best_tick = 0
    steps = 0
    for tick in range(max_ticks):
        if stop[3] > 0 and math.hypot(stop[0] - x, stop[1] - y) <= stop[2]:
            return _STOPPED, steps, v, w
        dist_m = math.hypot(gx - x, gy - y)
        if dist_m < best_m - _PROGRESS_M:
            best_m, best_tick = dist_m, tick
        elif tick - best_tick >= patience_ticks:
            return _BLOCKED, steps, v, w
        if dist_m <= tol_m:
            return _REACHED, steps, v, w
        # DWAPlanner._window_bounds
        v_lo = _pymax(-p_rev, v - max_accel * p_dt)
        v_hi = _pymin(p_speed, v + max_accel * p_dt)
        w_lo = _pymax(-p_yaw, w - max_yaw_accel * p_dt)
        w_hi = _pymin(p_yaw, w + max_yaw_accel * p_dt)
        best = dwa_kernel.score_tick(
            x, y, yaw, lin, ang, v_lo, v_hi, w_lo, w_hi, v_buf, w_buf, t, off, clear_tab,
            cost_tab, map_f[0], map_f[1], map_f[2], map_i[0], map_i[1], map_f[3], map_f[4],
            gx, gy, use_pot,
            pot_tab, pot_f[0], pot_f[1], pot_f[2], pot_i[0], pot_i[1], score_f[0], score_f[1],
            score_f[2], score_f[3], score_f[4], score_f[5], score_i[0], score_f[6], score_i[1])
        if best < 0:
            cmd_v, cmd_w = 0.0, 0.0
            blocked += 1
            if blocked >= _BLOCKED_PATIENCE_TICKS:
                return _BLOCKED, steps, 0.0, 0.0
        else:
            cmd_v, cmd_w = v_buf[best], w_buf[best]
            blocked = 0
        # Simulation.step, kinematic model
        sv = _pymin(_pymax(cmd_v, -max_rev), max_speed)
        sw = _pymin(_pymax(cmd_w, -max_yaw), max_yaw)
        if abs(sw) < 1e-9:
            nx, ny, nyaw = x + sv * dt * math.cos(yaw), y + sv * dt * math.sin(yaw), yaw
        else:
            nyaw = yaw + sw * dt
            r = sv / sw
            nx = x + r * (math.sin(nyaw) - math.sin(yaw))
            ny = y - r * (math.cos(nyaw) - math.cos(yaw))
            nyaw = math.atan2(math.sin(nyaw), math.cos(nyaw))
        collided = first_hit(nx, ny, nyaw, footprint, grid, cell_start, cell_items, shapes) >= 0
        if not collided:
            x, y, yaw = nx, ny, nyaw
        poses[steps, 0], poses[steps, 1], poses[steps, 2] = x, y, yaw
        commands[steps, 0], commands[steps, 1] = cmd_v, cmd_w
        steps += 1
        v, w = cmd_v, cmd_w
        if collided:
            return _COLLIDED, steps, v, w
    return _TIMED_OUT, steps, v, w


def supported(sim: Any, planner: DWAPlanner) -> bool:
    """True when the compiled loop reproduces ``drive_to_waypoint`` (without pass-through
    waypoints) for this pair: numba, the planner's kernel and a kinematic simulator."""
    model = getattr(sim, "kinematic_model", None)
    return AVAILABLE and planner.use_kernel and callable(model) and model() is not None


def _planner_arrays(planner: DWAPlanner, model: KinematicModel) -> tuple:
    """:meth:`DWAPlanner.kernel_constants` as the arrays :func:`drive_kinematic` takes, with
    the simulator's and the planner's limits and the loop's constants (cached on the planner
    per costmap and simulator model)."""
    map_args, tail = planner.kernel_constants()
    cached = getattr(planner, "_compiled_drive_args", None)
    if cached is not None and cached[0] is map_args and cached[1] is model:
        return cached[2]
    t, off, clear_tab, cost_tab, inv, ox, oy, nx, ny, lip, zero_cost_m = map_args
    required, circle, tol, path_bias, heading_bias, obstacle_bias, centre, stuck, n_ang = tail
    r = planner.robot
    p = planner.params
    max_ticks = math.ceil(p.timeout_s / planner.control_dt_s)
    patience_ticks = math.ceil(p.progress_timeout_s / planner.control_dt_s)
    args = (
        planner._lin_grid, planner._ang_grid, t, off, clear_tab, cost_tab,
        np.array([inv, ox, oy, lip, zero_cost_m]), np.array([nx, ny], dtype=np.int64),
        np.array([required, circle, tol, path_bias, heading_bias, obstacle_bias, stuck]),
        np.array([centre, n_ang], dtype=np.int64),
        np.array([model.dt_s, model.max_reverse_speed_mps, model.max_speed_mps,
                  model.max_yaw_rate_radps, planner.control_dt_s, r.max_reverse_speed_mps,
                  r.max_speed_mps, r.max_yaw_rate_radps, r.max_accel_mps2,
                  r.max_yaw_accel_radps2]),
        np.array([p.goal_tolerance_m, max_ticks, patience_ticks], dtype=np.float64),
        max_ticks,
    )
    planner._compiled_drive_args = (map_args, model, args)
    return args


@dataclass(frozen=True)
class CompiledFollow:
    """A :class:`FollowResult` and the steps it took (``poses (n, 3)``, ``commands (n, 2)``)."""

    result: FollowResult
    poses: np.ndarray
    commands: np.ndarray


_NO_POTENTIAL_F = np.array([1.0, 0.0, 0.0])
_NO_POTENTIAL_I = np.zeros(2, np.int64)


def drive(
    planner: DWAPlanner,
    model: KinematicModel,
    waypoint_xy_m: np.ndarray,
    pose: np.ndarray,
    velocity: tuple[float, float],
    stop_xy_m: np.ndarray | None = None,
    stop_radius_m: float = 0.0,
) -> CompiledFollow:
    """``drive_to_waypoint(planner, waypoint, pose, velocity, step, stop=within stop_radius_m
    of stop_xy_m)`` with the simulator's kinematic ``step``, compiled (module docstring)."""
    pose = np.asarray(pose, dtype=np.float64)
    goal = np.asarray(waypoint_xy_m, dtype=np.float64)[:2]
    x, y = float(pose[0]), float(pose[1])
    (lin, ang, t, off, clear_tab, cost_tab, map_f, map_i, score_f, score_i, limits, loop,
     max_ticks) = _planner_arrays(planner, model)
    use_pot = planner.goal_costmap is not None
    pot_tab, pot_f, pot_i = planner._no_potential, _NO_POTENTIAL_F, _NO_POTENTIAL_I
    dist_m = math.hypot(float(goal[0]) - x, float(goal[1]) - y)
    stop = np.zeros(4)
    stopped_now = False
    if stop_xy_m is not None:
        sx, sy = float(stop_xy_m[0]), float(stop_xy_m[1])
        stop[0], stop[1], stop[2], stop[3] = sx, sy, float(stop_radius_m), 1.0
        stopped_now = math.hypot(sx - x, sy - y) <= stop_radius_m
    if use_pot and dist_m > planner.params.goal_tolerance_m and not stopped_now:
        gm = planner._ensure_goal_map(pose, goal)
        pot_tab, pot_f, pot_i = gm.potential_table, gm.lookup_f, gm.lookup_i
    poses = np.empty((max_ticks, 3))
    commands = np.empty((max_ticks, 2))
    ch = model.checker
    code, steps, v, w = drive_kinematic(
        np.array((x, y, float(pose[2]), float(velocity[0]), float(velocity[1]))), goal, stop,
        limits, loop, lin, ang, planner._v_buf, planner._w_buf, t, off, clear_tab, cost_tab,
        map_f, map_i, use_pot, pot_tab, pot_f, pot_i, score_f, score_i,
        ch.footprint, ch.grid_origin, ch.cell_start, ch.cell_items, ch.shapes, poses, commands)
    final = poses[steps - 1].copy() if steps else pose.copy()
    result = FollowResult(OUTCOMES[code], final, (float(v), float(w)), int(steps))
    return CompiledFollow(result, poses[:steps], commands[:steps])
