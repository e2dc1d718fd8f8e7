"""DWA-style local planner for a differential-drive robot (ROS ``dwa_local_planner``-like).

Each control tick :meth:`DWAPlanner.command` samples ``linear_samples x angular_samples``
velocity pairs inside the dynamic window (what the acceleration limits allow within one control
period), rolls each out as a constant-velocity arc for ``sim_time_s`` (0.1 s steps), discards
the ones whose footprint (covering circles, :class:`~bcnav_pipeline.nav.footprint.Footprint`)
comes closer to an obstacle than ``circle_radius + footprint_padding_m``, and picks the lowest
score::

    path_distance_bias * min(goal distance at the end of the arc,
                             closest goal distance on the arc + goal_tolerance_m)  [m]
  + heading_bias       * |heading error at the end|            [rad]
  + obstacle_cost_bias * max costmap cost along the arc        [0..252]
                         less the cost of the robot's cell (clipped at 0)

The goal distance is, as in base_local_planner's goal map, the cost-to-go of a small grid
Dijkstra from the waypoint over a window around robot and waypoint (built once per waypoint on
the planning costmap), so arcs are not drawn into dead ends behind corners; without a
``goal_costmap`` it is Euclidean. This is the hot path of generation and evaluation: with numba
installed each tick runs in one compiled loop (:mod:`bcnav_pipeline.nav.dwa_kernel`: ~20 us
inside the evaluation's drive loop, ~10-20x the numpy code; arcs that fall below the clearance
threshold are dropped early, the headings are computed once per omega sample, lookups whose
outcome the clearance field already bounds are skipped, and the heading term is computed only
for arcs that can still win), else all trajectories are scored at once in numpy
(~250-450 us); both give bit-identical commands (``use_kernel=False`` forces numpy). ``command(..., pass_through_m=...)`` scores against a point beyond an
intermediate waypoint so the robot does not brake for it.

:func:`drive_to_waypoint` runs the planner against any ``step(v, omega) -> (pose, collided)``
callback (the simulator) and reports ``reached`` / ``blocked`` / ``timed_out`` / ``collided``
/ ``stopped``. Numpy (numba optional), no I/O, no simulator import.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

import numpy as np

from bcnav_pipeline.config import LocalPlannerParams, RobotParams
from bcnav_pipeline.nav import dwa_kernel
from bcnav_pipeline.nav.costmap import INSCRIBED, Costmap
from bcnav_pipeline.nav.footprint import Footprint
from bcnav_pipeline.nav.global_planner import GoalMap, window_goal_map

Status = Literal["driving", "reached", "blocked"]
Outcome = Literal["reached", "blocked", "timed_out", "collided", "stopped"]

_ROLLOUT_DT_S = 0.1
_STUCK_SPEED = 1e-3
_GOAL_MAP_MARGIN_M = 2.0
_PROGRESS_M = 0.05
BLOCKED_PATIENCE_TICKS = 5
_PASS_RADIUS_M = 0.5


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
        goal_costmap: Costmap | None = None,
        cost_weight: float = 3.0,
        use_kernel: bool | None = None,
    ) -> None:
        # use_kernel: score with the numba kernel (None: when numba is installed); False
        # forces the numpy reference (identical results, ~10x slower).
        self.use_kernel = dwa_kernel.AVAILABLE if use_kernel is None else (
            use_kernel and dwa_kernel.AVAILABLE)
        self.costmap = costmap
        self.goal_costmap = goal_costmap
        self.cost_weight = cost_weight
        self._goal_map: GoalMap | None = None
        self._goal_map_for: tuple[float, float] | None = None
        self._pass_through_for: tuple[float, float] | None = None
        self._pass_through = np.zeros(2)
        self.params = params
        self.robot = robot
        self.control_dt_s = control_dt_s
        self.footprint = Footprint.from_robot(robot)
        self.required_clearance_m = self.footprint.circle_radius_m + params.footprint_padding_m
        self._offsets = self.footprint.circle_offsets_m()
        steps = max(1, round(params.sim_time_s / _ROLLOUT_DT_S))
        # Step 0 is the current pose (its clearance and cost come with the same lookups).
        self._t_s = _ROLLOUT_DT_S * np.arange(0, steps + 1)
        lin, ang = np.meshgrid(np.linspace(0.0, 1.0, params.linear_samples),
                               np.linspace(-1.0, 1.0, params.angular_samples), indexing="ij")
        self._lin_grid, self._ang_grid = lin.ravel(), ang.ravel()
        centre = np.flatnonzero(np.abs(self._offsets) < 1e-12)
        self._centre_circle = int(centre[0]) if len(centre) else None
        self._no_potential = np.full(1, np.inf)
        self._v_buf = np.empty(len(self._lin_grid))
        self._kernel_args_for: Costmap | None = None
        self._kernel_map_args: tuple = ()
        self._kernel_tail: tuple = ()
        self._w_buf = np.empty(len(self._lin_grid))

    # -- geometry ---------------------------------------------------------------------------

    def footprint_clearance_m(self, poses: np.ndarray) -> np.ndarray:
        """Smallest covering-circle clearance of poses ``(..., 3)`` [m]."""
        poses = np.asarray(poses, dtype=np.float64)
        return self._circle_clearance(poses[..., 0], poses[..., 1], poses[..., 2]).min(axis=-1)

    def _circle_clearance(self, x: np.ndarray, y: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """Clearance of each covering circle, shape ``(..., n_circles)`` [m]."""
        off = self._offsets
        cx = x[..., None] + np.cos(yaw)[..., None] * off
        cy = y[..., None] + np.sin(yaw)[..., None] * off
        return self.costmap.clearance_table[self.costmap.flat_index(cx, cy)]

    def is_pose_free(self, pose: np.ndarray) -> bool:
        """True where the footprint at ``pose`` keeps the required clearance."""
        return bool(self.footprint_clearance_m(pose) >= self.required_clearance_m)

    def _window_bounds(self, v_mps: float, omega_radps: float
                       ) -> tuple[float, float, float, float]:
        """(v_lo, v_hi, omega_lo, omega_hi) of the dynamic window."""
        r, dt = self.robot, self.control_dt_s
        v_lo = max(-r.max_reverse_speed_mps, v_mps - r.max_accel_mps2 * dt)
        v_hi = min(r.max_speed_mps, v_mps + r.max_accel_mps2 * dt)
        w_lo = max(-r.max_yaw_rate_radps, omega_radps - r.max_yaw_accel_radps2 * dt)
        w_hi = min(r.max_yaw_rate_radps, omega_radps + r.max_yaw_accel_radps2 * dt)
        return v_lo, v_hi, w_lo, w_hi

    def _window(self, v_mps: float, omega_radps: float) -> tuple[np.ndarray, np.ndarray]:
        """The sampled (v, omega) pairs of the dynamic window, each shape (S,)."""
        v_lo, v_hi, w_lo, w_hi = self._window_bounds(v_mps, omega_radps)
        v = v_lo + (v_hi - v_lo) * self._lin_grid
        w = (w_lo + w_hi) / 2.0 + (w_hi - w_lo) / 2.0 * self._ang_grid
        return v, w

    def reset(self) -> None:
        """Forget the cached goal map (start of an episode: results then depend only on the
        episode's own inputs, whatever ran before in this process)."""
        self._goal_map = None
        self._goal_map_for = None
        self._pass_through_for = None

    # -- goal distance ----------------------------------------------------------------------

    def _goal_distance_m(
        self, pose: np.ndarray, goal: np.ndarray, x: np.ndarray, y: np.ndarray,
        euclid: np.ndarray,
    ) -> np.ndarray:
        """Distance to ``goal`` from points ``(x, y)`` (``euclid``: their Euclidean distance):
        the obstacle-aware grid potential of a window around robot and goal
        (base_local_planner's goal map) when a ``goal_costmap`` is set and the goal cell is
        reachable, else Euclidean."""
        if self.goal_costmap is None:
            return euclid
        goal_map = self._ensure_goal_map(pose, goal)
        pot = goal_map.potential_table[goal_map.costmap.flat_index(x, y)]
        if not np.isfinite(pot).any():
            return euclid
        # Unreachable cells: keep them ordered by Euclidean distance, behind every reachable one.
        return np.where(np.isfinite(pot), pot, 1e3 + euclid)

    def _ensure_goal_map(self, pose: np.ndarray, goal: np.ndarray) -> GoalMap:
        """The goal map of ``goal`` (built on the first call for a new goal)."""
        assert self.goal_costmap is not None
        key = (float(goal[0]), float(goal[1]))
        if self._goal_map_for != key:
            lo = np.minimum(pose[:2], goal) - _GOAL_MAP_MARGIN_M
            hi = np.maximum(pose[:2], goal) + _GOAL_MAP_MARGIN_M
            self._goal_map = window_goal_map(self.goal_costmap, lo, hi, goal, self.cost_weight)
            self._goal_map_for = key
        assert self._goal_map is not None
        return self._goal_map

    def _pass_through_target(
        self, pose: np.ndarray, waypoint: np.ndarray, dist_m: float, beyond_m: float
    ) -> np.ndarray:
        """The scoring target of a pass-through waypoint, fixed per waypoint (so its goal map
        is built once): ``beyond_m`` past it along the line from where the robot was when the
        waypoint was first seen, if that point is free, else the waypoint itself."""
        key = (float(waypoint[0]), float(waypoint[1]))
        if self._pass_through_for != key:
            direction = (waypoint - pose[:2]) / max(dist_m, 1e-9)
            target = waypoint + beyond_m * direction
            free = self.costmap.cost_at(target) < INSCRIBED
            self._pass_through_for = key
            self._pass_through = target if free else waypoint
        return self._pass_through

    # -- control ----------------------------------------------------------------------------

    def command(
        self,
        pose: np.ndarray,
        velocity: tuple[float, float],
        waypoint_xy_m: np.ndarray,
        pass_through_m: float = 0.0,
    ) -> LocalCommand:
        """Velocities for this tick towards ``waypoint_xy_m``; ``reached`` within
        ``goal_tolerance_m`` (zero command), ``blocked`` when no admissible motion remains.

        ``pass_through_m`` > 0 treats the waypoint as intermediate: the arcs are scored against
        a point that far beyond it (on the line from the robot through it, when that point is
        free), so the robot does not brake for it; ``reached`` still refers to the waypoint."""
        pose = np.asarray(pose, dtype=np.float64)
        goal = np.asarray(waypoint_xy_m, dtype=np.float64)[:2]
        dist_m = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        if dist_m <= self.params.goal_tolerance_m:
            return LocalCommand(0.0, 0.0, "reached")
        if pass_through_m > 0:
            goal = self._pass_through_target(pose, goal, dist_m, pass_through_m)
        if self.use_kernel:
            return self._command_kernel(pose, goal, velocity)
        v, w = self._window(*velocity)
        x0, y0, th0 = float(pose[0]), float(pose[1]), float(pose[2])
        # Constant-velocity arcs, (S, K); sin/cos of the headings serve the footprint too.
        t = self._t_s[None, :]
        th = th0 + w[:, None] * t
        sin_th, cos_th = arc_headings(th0, w, self._t_s)
        straight = np.abs(w) < 1e-6
        r = (v / np.where(straight, 1.0, w))[:, None]
        s0, c0 = math.sin(th0), math.cos(th0)
        vt = v[:, None] * t
        sc = straight[:, None]
        tx = np.where(sc, x0 + vt * c0, x0 + r * (sin_th - s0))
        ty = np.where(sc, y0 + vt * s0, y0 - r * (cos_th - c0))
        cm = self.costmap
        off = self._offsets
        idx = cm.flat_index(tx[..., None] + cos_th[..., None] * off,
                            ty[..., None] + sin_th[..., None] * off)  # (S, K, circles)
        clearance = cm.clearance_table[idx].min(axis=(1, 2))
        now_clearance = float(cm.clearance_table[idx[0, 0]].min()) - 1e-6
        # Moves that keep the required clearance (circle radius + padding) are admissible; so,
        # when the robot already brushes an obstacle, are moves that do not bring it any closer
        # (escape). When that leaves no move, the padding is dropped (the clearance lookup is
        # conservative by a cell diagonal already): a robot parallel to a wall must not freeze
        # because its circles cross into the next 5 cm column.
        thresholds = (min(self.required_clearance_m, now_clearance),
                      min(self.footprint.circle_radius_m, now_clearance))
        if not (clearance >= thresholds[-1]).any():
            return LocalCommand(0.0, 0.0, "blocked")
        p = self.params
        ax, ay = tx[:, 1:], ty[:, 1:]  # the arcs without the current pose
        dx, dy = goal[0] - ax, goal[1] - ay
        euclid = np.sqrt(dx * dx + dy * dy)  # (not np.hypot: bit-identical to the kernel)
        goal_dist = self._goal_distance_m(pose, goal, ax, ay, euclid)
        # The closest approach along the arc counts too (plus the tolerance), so slowing down
        # near the waypoint is not penalised for the overshoot of a constant-velocity rollout.
        # Ending *at* the waypoint scores best: like DWA approaching a goal, the robot slows
        # down towards each waypoint (measured: ~0.55 m/s mean speed on urban_train).
        along = euclid.min(axis=1)
        # math.atan2 (libm), not np.arctan2 (SIMD, differs in the last bit), so the numba
        # kernel, which uses libm too, gives bit-identical scores.
        bearing = _atan2(goal[1] - ty[:, -1], goal[0] - tx[:, -1]).astype(np.float64) - th[:, -1]
        heading_err = np.abs(_atan2(np.sin(bearing), np.cos(bearing)).astype(np.float64))
        heading_err = np.where(along <= p.goal_tolerance_m, 0.0, heading_err)
        centre_idx = idx[..., self._centre_circle] if self._centre_circle is not None else (
            cm.flat_index(tx, ty))
        # Only cost *gained* along the arc counts, so a robot already in inflated space is
        # not frozen there by arcs that stay at its current cost level.
        arc_cost = cm.cost_table[centre_idx]
        obstacle = (arc_cost.max(axis=1) - arc_cost[0, 0]).astype(np.float64)
        score = (
            p.path_distance_bias
            * np.minimum(goal_dist[:, -1], goal_dist.min(axis=1) + p.goal_tolerance_m)
            + p.heading_bias * heading_err
            + p.obstacle_cost_bias * obstacle
        )
        moving = (np.abs(v) >= _STUCK_SPEED) | (np.abs(w) >= _STUCK_SPEED)
        for threshold in thresholds:
            masked = np.where(clearance >= threshold, score, np.inf)
            best = int(np.argmin(masked))
            if np.isfinite(masked[best]) and moving[best]:
                return LocalCommand(float(v[best]), float(w[best]), "driving")
        return LocalCommand(0.0, 0.0, "blocked")


    def kernel_constants(self) -> tuple[tuple, tuple]:
        """:func:`dwa_kernel.score_tick`'s fixed arguments, built once per costmap:
        ``(t, offsets, clearance_table, cost_table, 1/resolution, origin x, origin y, nx, ny,
        lip, zero_cost_m)`` (the last two: :func:`dwa_kernel.clearance_bounds`) and the scoring
        tail ``(required clearance, circle radius, goal tolerance, path,
        heading and obstacle biases, centre circle (-1: none), stuck speed, angular samples)``.
        """
        cm = self.costmap
        if self._kernel_args_for is not cm:
            ny, nx = cm.cost.shape
            p = self.params
            self._kernel_map_args = (
                self._t_s, self._offsets, cm.clearance_table, cm.cost_table,
                1.0 / cm.resolution_m, float(cm.origin_xy_m[0]), float(cm.origin_xy_m[1]), nx, ny,
                *dwa_kernel.clearance_bounds(cm.clearance_m, cm.cost, cm.resolution_m))
            self._kernel_tail = (
                self.required_clearance_m, self.footprint.circle_radius_m, p.goal_tolerance_m,
                p.path_distance_bias, p.heading_bias, p.obstacle_cost_bias,
                -1 if self._centre_circle is None else self._centre_circle, _STUCK_SPEED,
                p.angular_samples)
            self._kernel_args_for = cm
        return self._kernel_map_args, self._kernel_tail

    def _command_kernel(self, pose: np.ndarray, goal: np.ndarray,
                        velocity: tuple[float, float]) -> LocalCommand:
        """:meth:`command`'s scoring in the numba kernel (same result as the numpy code)."""
        map_args, tail = self.kernel_constants()
        pot, pinv, pox, poy, pnx, pny = self._no_potential, 1.0, 0.0, 0.0, 0, 0
        use_pot = self.goal_costmap is not None
        v, w = self._v_buf, self._w_buf
        args = (float(pose[0]), float(pose[1]), float(pose[2]), self._lin_grid, self._ang_grid,
                *self._window_bounds(float(velocity[0]), float(velocity[1])), v, w,
                *map_args, float(goal[0]), float(goal[1]))
        if use_pot and self._goal_map_for != (float(goal[0]), float(goal[1])):
            # Like the numpy code, build a new goal's map only when some arc is admissible
            # (it depends on the pose it is first built from).
            probe = dwa_kernel.score_tick(*args, False, pot, pinv, pox, poy, pnx, pny, *tail)
            if probe == dwa_kernel.BLOCKED:
                return LocalCommand(0.0, 0.0, "blocked")
            self._ensure_goal_map(pose, goal)
        if use_pot:
            gm = self._goal_map
            assert gm is not None
            pot = gm.potential_table
            pny, pnx = gm.costmap.cost.shape
            pinv = 1.0 / gm.costmap.resolution_m
            pox, poy = gm.costmap.origin_xy_m
        best = dwa_kernel.score_tick(*args, use_pot, pot, pinv, float(pox), float(poy), pnx, pny,
                                     *tail)
        if best < 0:
            return LocalCommand(0.0, 0.0, "blocked")
        return LocalCommand(float(v[best]), float(w[best]), "driving")


_atan2 = np.frompyfunc(math.atan2, 2, 1)
_sin = np.frompyfunc(math.sin, 1, 1)
_cos = np.frompyfunc(math.cos, 1, 1)


def arc_headings(th0: float, omega: np.ndarray, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(sin, cos)`` of the headings ``th0 + omega * t`` of constant-velocity arcs at the
    uniform rollout times ``t_s``, shape ``(len(omega), len(t_s))``: step by step, rotating the
    previous step's pair by ``omega * dt`` (libm's sin and cos of that angle), so the numba
    kernel, which does the same, gets the same bits; within ~1e-15 of ``np.sin(th)``."""
    n_k = len(t_s)
    sin_th = np.empty((len(omega), n_k))
    cos_th = np.empty((len(omega), n_k))
    sin_th[:, 0], cos_th[:, 0] = math.sin(th0), math.cos(th0)
    if n_k > 1:
        step = omega * (t_s[1] - t_s[0])
        rot_s, rot_c = _sin(step).astype(np.float64), _cos(step).astype(np.float64)
        for k in range(1, n_k):
            sp, cp = sin_th[:, k - 1], cos_th[:, k - 1]
            sin_th[:, k] = sp * rot_c + cp * rot_s
            cos_th[:, k] = cp * rot_c - sp * rot_s
    return sin_th, cos_th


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
    blocked_patience_ticks: int = BLOCKED_PATIENCE_TICKS,
    pass_through_m: float = 0.0,
) -> FollowResult:
    """Drive with ``planner`` until the waypoint is reached, the robot is blocked for
    ``blocked_patience_ticks`` consecutive ticks or makes no progress towards the waypoint for
    ``progress_timeout_s`` (both ``blocked``), ``timeout_s`` elapses, ``step`` reports a
    collision, or ``stop(pose)`` says so (e.g. the final goal is within tolerance).

    ``step(v, omega)`` applies one control period and returns ``(pose, collided)``; it is where
    the caller records frames. ``velocity`` is the currently executed ``(v, omega)``.
    """
    pose = np.asarray(pose, dtype=np.float64)
    goal = np.asarray(waypoint_xy_m, dtype=np.float64)[:2]
    max_ticks = math.ceil(planner.params.timeout_s / planner.control_dt_s)
    patience_ticks = math.ceil(planner.params.progress_timeout_s / planner.control_dt_s)
    blocked = 0
    best_m, best_tick = math.inf, 0
    closest_m = math.inf
    for tick in range(max_ticks):
        if stop is not None and stop(pose):
            return FollowResult("stopped", pose, velocity, tick)
        dist_m = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        if pass_through_m > 0 and closest_m <= _PASS_RADIUS_M and dist_m > closest_m + 0.01:
            # a pass-through waypoint counts as reached once the robot, having come within
            # _PASS_RADIUS_M, moves away from it again
            return FollowResult("reached", pose, velocity, tick)
        closest_m = min(closest_m, dist_m)
        if dist_m < best_m - _PROGRESS_M:
            best_m, best_tick = dist_m, tick
        elif tick - best_tick >= patience_ticks:
            return FollowResult("blocked", pose, velocity, tick)
        cmd = planner.command(pose, velocity, waypoint_xy_m, pass_through_m)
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
