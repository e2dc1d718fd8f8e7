"""The DWA local planner's scoring in numpy: the reference of
:func:`bcnav_pipeline.nav.dwa_kernel.score_tick` (and so of :meth:`DWAPlanner.command`).

All sampled arcs are rolled out and scored at once; the kernel computes the same floats
operation by operation (libm's ``atan2``, ``sin``, ``cos`` through ``math``, not numpy's SIMD
versions, which differ in the last bit) and skips only work that cannot change the choice.
"""

from __future__ import annotations

import math

import numpy as np

from bcnav_pipeline.nav.global_planner import GoalMap, window_goal_map
from bcnav_pipeline.nav.local_planner import DWAPlanner, LocalCommand

_STUCK_SPEED_MPS = 1e-3
_GOAL_MAP_MARGIN_M = 2.0

_atan2 = np.frompyfunc(math.atan2, 2, 1)
_sin = np.frompyfunc(math.sin, 1, 1)
_cos = np.frompyfunc(math.cos, 1, 1)


def arc_headings(th0: float, omega: np.ndarray, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(sin, cos)`` of the headings ``th0 + omega * t`` of constant-velocity arcs at the
    uniform rollout times ``t_s``, shape ``(len(omega), len(t_s))``: step by step, rotating the
    previous step's pair by ``omega * dt`` (libm's sin and cos of that angle), as the kernel
    does; within ~1e-15 of ``np.sin(th)``."""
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


class ReferenceDWAPlanner:
    """:meth:`DWAPlanner.command` of ``planner``'s configuration, scored in numpy, with its
    own per-episode state (pass-through target, goal map)."""

    def __init__(self, planner: DWAPlanner) -> None:
        self.planner = DWAPlanner(planner.costmap, planner.params, planner.robot,
                                  planner.control_dt_s, goal_costmap=planner.goal_costmap,
                                  cost_weight=planner.cost_weight)
        self.params = planner.params
        self.control_dt_s = planner.control_dt_s
        self.reset()

    def reset(self) -> None:
        self.planner.reset()
        self._goal_map: GoalMap | None = None
        self._goal_map_for: tuple[float, float] | None = None

    def _window(self, v_mps: float, omega_radps: float) -> tuple[np.ndarray, np.ndarray]:
        """The sampled (v, omega) pairs of the dynamic window, each shape (S,)."""
        r, dt, p = self.planner.robot, self.control_dt_s, self.params
        v_lo = max(-r.max_reverse_speed_mps, v_mps - r.max_accel_mps2 * dt)
        v_hi = min(r.max_speed_mps, v_mps + r.max_accel_mps2 * dt)
        w_lo = max(-r.max_yaw_rate_radps, omega_radps - r.max_yaw_accel_radps2 * dt)
        w_hi = min(r.max_yaw_rate_radps, omega_radps + r.max_yaw_accel_radps2 * dt)
        lin, ang = np.meshgrid(np.linspace(0.0, 1.0, p.linear_samples),
                               np.linspace(-1.0, 1.0, p.angular_samples), indexing="ij")
        v = v_lo + (v_hi - v_lo) * lin.ravel()
        w = (w_lo + w_hi) / 2.0 + (w_hi - w_lo) / 2.0 * ang.ravel()
        return v, w

    def _goal_map_of(self, pose: np.ndarray, goal: np.ndarray) -> GoalMap | None:
        """The goal map of ``goal``, built from ``pose`` when the goal is new (None: no goal
        costmap)."""
        if self.planner.goal_costmap is None:
            return None
        key = (float(goal[0]), float(goal[1]))
        if self._goal_map_for != key:
            lo = np.minimum(pose[:2], goal) - _GOAL_MAP_MARGIN_M
            hi = np.maximum(pose[:2], goal) + _GOAL_MAP_MARGIN_M
            self._goal_map = window_goal_map(self.planner.goal_costmap, lo, hi, goal,
                                             self.planner.cost_weight)
            self._goal_map_for = key
        return self._goal_map

    def command(self, pose: np.ndarray, velocity: tuple[float, float],
                waypoint_xy_m: np.ndarray, pass_through_m: float = 0.0) -> LocalCommand:
        pose = np.asarray(pose, dtype=np.float64)
        goal = np.asarray(waypoint_xy_m, dtype=np.float64)[:2]
        dist_m = math.hypot(goal[0] - pose[0], goal[1] - pose[1])
        if dist_m <= self.params.goal_tolerance_m:
            return LocalCommand(0.0, 0.0, "reached")
        goal = self.planner.scoring_target(pose, goal, pass_through_m)
        goal_map = self._goal_map_of(pose, goal)
        planner, p = self.planner, self.params
        v, w = self._window(float(velocity[0]), float(velocity[1]))
        x0, y0, th0 = float(pose[0]), float(pose[1]), float(pose[2])
        # Constant-velocity arcs, (S, K); sin/cos of the headings serve the footprint too.
        t_s = planner.scorer.rollout_t_s
        t = t_s[None, :]
        th = th0 + w[:, None] * t
        sin_th, cos_th = arc_headings(th0, w, t_s)
        straight = np.abs(w) < 1e-6
        r = (v / np.where(straight, 1.0, w))[:, None]
        s0, c0 = math.sin(th0), math.cos(th0)
        vt = v[:, None] * t
        sc = straight[:, None]
        tx = np.where(sc, x0 + vt * c0, x0 + r * (sin_th - s0))
        ty = np.where(sc, y0 + vt * s0, y0 - r * (cos_th - c0))
        cm = planner.costmap
        off = planner.footprint.circle_offsets_m()
        idx = cm.flat_index(tx[..., None] + cos_th[..., None] * off,
                            ty[..., None] + sin_th[..., None] * off)  # (S, K, circles)
        clearance = cm.clearance_table[idx].min(axis=(1, 2))
        now_clearance = float(cm.clearance_table[idx[0, 0]].min()) - 1e-6
        # admissible: the required clearance, or (brushing an obstacle) no closer than now;
        # failing that, without the padding
        thresholds = (min(planner.required_clearance_m, now_clearance),
                      min(planner.footprint.circle_radius_m, now_clearance))
        if not (clearance >= thresholds[-1]).any():
            return LocalCommand(0.0, 0.0, "blocked")
        ax, ay = tx[:, 1:], ty[:, 1:]  # the arcs without the current pose
        dx, dy = goal[0] - ax, goal[1] - ay
        euclid = np.sqrt(dx * dx + dy * dy)  # (not np.hypot: bit-identical to the kernel)
        goal_dist = _goal_distance_m(goal_map, ax, ay, euclid)
        along = euclid.min(axis=1)
        bearing = _atan2(goal[1] - ty[:, -1], goal[0] - tx[:, -1]).astype(np.float64) - th[:, -1]
        heading_err = np.abs(_atan2(np.sin(bearing), np.cos(bearing)).astype(np.float64))
        heading_err = np.where(along <= p.goal_tolerance_m, 0.0, heading_err)
        centre = np.flatnonzero(np.abs(off) < 1e-12)
        centre_idx = idx[..., int(centre[0])] if len(centre) else cm.flat_index(tx, ty)
        arc_cost = cm.cost_table[centre_idx]
        obstacle = (arc_cost.max(axis=1) - arc_cost[0, 0]).astype(np.float64)
        score = (
            p.path_distance_bias
            * np.minimum(goal_dist[:, -1], goal_dist.min(axis=1) + p.goal_tolerance_m)
            + p.heading_bias * heading_err
            + p.obstacle_cost_bias * obstacle
        )
        moving = (np.abs(v) >= _STUCK_SPEED_MPS) | (np.abs(w) >= _STUCK_SPEED_MPS)
        for threshold in thresholds:
            masked = np.where(clearance >= threshold, score, np.inf)
            best = int(np.argmin(masked))
            if np.isfinite(masked[best]) and moving[best]:
                return LocalCommand(float(v[best]), float(w[best]), "driving")
        return LocalCommand(0.0, 0.0, "blocked")


def _goal_distance_m(goal_map: GoalMap | None, x: np.ndarray, y: np.ndarray,
                     euclid: np.ndarray) -> np.ndarray:
    """The goal map's potential at points ``(x, y)`` when some point reaches the goal, else
    their Euclidean distance ``euclid``."""
    if goal_map is None:
        return euclid
    pot = goal_map.potential_table[goal_map.costmap.flat_index(x, y)]
    if not np.isfinite(pot).any():
        return euclid
    # Unreachable cells: keep them ordered by Euclidean distance, behind every reachable one.
    return np.where(np.isfinite(pot), pot, 1e3 + euclid)
