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

Moves that keep the required clearance are admissible; so, when the robot already brushes an
obstacle, are moves that do not bring it any closer (escape). When that leaves no move, the
padding is dropped (the clearance lookup is conservative by a cell diagonal already): a robot
parallel to a wall must not freeze because its circles cross into the next 5 cm column. The
closest approach along the arc counts (plus the tolerance), so slowing down near the waypoint
is not penalised for the overshoot of a constant-velocity rollout: like DWA approaching a goal,
the robot slows down towards each waypoint. Only cost *gained* along the arc counts, so a robot
already in inflated space is not frozen there by arcs that stay at its current cost level.

The goal distance is, as in base_local_planner's goal map, the cost-to-go of a small grid
Dijkstra from the scoring target over a window around robot and target (built once per target
on the planning costmap, from the pose where the target is first scored), so arcs are not drawn
into dead ends behind corners; without a ``goal_costmap`` it is Euclidean. A pass-through
waypoint (``pass_through_m`` > 0) is scored against a point that far beyond it, so the robot
does not brake for it.

The scoring runs compiled (:func:`bcnav_pipeline.nav.dwa_kernel.score_tick`, on the planner's
:attr:`DWAPlanner.scorer`); :func:`bcnav_pipeline.nav.drive.drive_to_waypoint` runs it tick by
tick to a waypoint. No I/O, no simulator import.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from bcnav_pipeline.config import LocalPlannerParams, RobotParams
from bcnav_pipeline.nav import dwa_kernel
from bcnav_pipeline.nav.costmap import INSCRIBED, Costmap
from bcnav_pipeline.nav.dwa_kernel import NO_GOAL_POTENTIAL, DWAScorer, GoalPotential
from bcnav_pipeline.nav.footprint import Footprint
from bcnav_pipeline.nav.global_planner import window_goal_map

Status = Literal["driving", "reached", "blocked"]

ROLLOUT_DT_S = 0.1
_STUCK_SPEED_MPS = 1e-3
_GOAL_MAP_MARGIN_M = 2.0


@dataclass(frozen=True)
class LocalCommand:
    """One control decision: velocities to send and the planner's status."""

    v_mps: float
    omega_radps: float
    status: Status


class DWAPlanner:
    """Dynamic-window planner on a fixed costmap (the static world).

    The planner keeps two things per episode (:meth:`reset` forgets them): the scoring target
    of the current pass-through waypoint and the goal map of the current scoring target.
    """

    def __init__(
        self,
        costmap: Costmap,
        params: LocalPlannerParams,
        robot: RobotParams,
        control_dt_s: float,
        goal_costmap: Costmap | None = None,
        cost_weight: float = 3.0,
    ) -> None:
        self._costmap = costmap
        self._goal_costmap = goal_costmap
        self.cost_weight = cost_weight
        self.params = params
        self.robot = robot
        self.control_dt_s = control_dt_s
        self.footprint = Footprint.from_robot(robot)
        self.required_clearance_m = self.footprint.circle_radius_m + params.footprint_padding_m
        self._offsets = self.footprint.circle_offsets_m()
        self.scorer = self._build_scorer()
        self.reset()

    def _build_scorer(self) -> DWAScorer:
        p, r, cm = self.params, self.robot, self._costmap
        steps = max(1, round(p.sim_time_s / ROLLOUT_DT_S))
        lin, ang = np.meshgrid(np.linspace(0.0, 1.0, p.linear_samples),
                               np.linspace(-1.0, 1.0, p.angular_samples), indexing="ij")
        centre = np.flatnonzero(np.abs(self._offsets) < 1e-12)
        lip, zero_cost_m = dwa_kernel.clearance_bounds(cm.clearance_m, cm.cost, cm.resolution_m)
        return DWAScorer(
            control_dt_s=float(self.control_dt_s), max_speed_mps=float(r.max_speed_mps),
            max_reverse_speed_mps=float(r.max_reverse_speed_mps),
            max_yaw_rate_radps=float(r.max_yaw_rate_radps),
            max_accel_mps2=float(r.max_accel_mps2),
            max_yaw_accel_radps2=float(r.max_yaw_accel_radps2),
            linear_grid=np.ascontiguousarray(lin.ravel()),
            angular_grid=np.ascontiguousarray(ang.ravel()), angular_samples=int(p.angular_samples),
            # step 0 is the current pose (its clearance and cost come with the same lookups)
            rollout_t_s=ROLLOUT_DT_S * np.arange(0, steps + 1),
            circle_offsets_m=self._offsets, centre_circle=int(centre[0]) if len(centre) else -1,
            circle_radius_m=float(self.footprint.circle_radius_m),
            required_clearance_m=float(self.required_clearance_m),
            clearance_table=cm.clearance_table, cost_table=cm.cost_table, grid=cm.lookup,
            lip=float(lip), zero_cost_m=float(zero_cost_m),
            goal_tolerance_m=float(p.goal_tolerance_m),
            path_distance_bias=float(p.path_distance_bias), heading_bias=float(p.heading_bias),
            obstacle_cost_bias=float(p.obstacle_cost_bias), stuck_speed_mps=_STUCK_SPEED_MPS,
        )

    @property
    def costmap(self) -> Costmap:
        """The costmap the arcs are checked and costed on (fixed: :attr:`scorer` holds it)."""
        return self._costmap

    @property
    def goal_costmap(self) -> Costmap | None:
        """The planning costmap the goal maps are built on (None: Euclidean goal distance)."""
        return self._goal_costmap

    # -- geometry ---------------------------------------------------------------------------

    def footprint_clearance_m(self, poses: np.ndarray) -> np.ndarray:
        """Smallest covering-circle clearance of poses ``(..., 3)`` [m]."""
        poses = np.asarray(poses, dtype=np.float64)
        x, y, yaw = poses[..., 0], poses[..., 1], poses[..., 2]
        off = self._offsets
        cx = x[..., None] + np.cos(yaw)[..., None] * off
        cy = y[..., None] + np.sin(yaw)[..., None] * off
        return self._costmap.clearance_table[self._costmap.flat_index(cx, cy)].min(axis=-1)

    def is_pose_free(self, pose: np.ndarray) -> bool:
        """True where the footprint at ``pose`` keeps the required clearance."""
        return bool(self.footprint_clearance_m(pose) >= self.required_clearance_m)

    # -- per-episode state ------------------------------------------------------------------

    def reset(self) -> None:
        """Forget the pass-through target and the goal map (start of an episode: results then
        depend only on the episode's own inputs, whatever ran before in this process)."""
        self._pass_through_for: tuple[float, float] | None = None
        self._pass_through = np.zeros(2)
        self._potential_for: tuple[float, float] | None = None
        self._potential = NO_GOAL_POTENTIAL

    def scoring_target(self, pose: np.ndarray, waypoint_xy_m: np.ndarray,
                       pass_through_m: float = 0.0) -> np.ndarray:
        """What the arcs towards ``waypoint_xy_m`` are scored against: the waypoint itself, or
        for a pass-through waypoint (``pass_through_m`` > 0) the point ``pass_through_m``
        beyond it on the line from where the robot was when the waypoint was first seen, if
        that point is free (fixed per waypoint, so its goal map is built once)."""
        pose = np.asarray(pose, dtype=np.float64)
        waypoint = np.asarray(waypoint_xy_m, dtype=np.float64)[:2]
        if pass_through_m <= 0:
            return waypoint
        key = (float(waypoint[0]), float(waypoint[1]))
        if self._pass_through_for != key:
            dist_m = math.hypot(waypoint[0] - pose[0], waypoint[1] - pose[1])
            direction = (waypoint - pose[:2]) / max(dist_m, 1e-9)
            target = waypoint + pass_through_m * direction
            free = self._costmap.cost_at(target) < INSCRIBED
            self._pass_through_for = key
            self._pass_through = target if free else waypoint
        return self._pass_through

    def goal_potential(self, pose: np.ndarray, target_xy_m: np.ndarray) -> GoalPotential:
        """The goal map of a scoring target as the scoring reads it: for a new target, the
        obstacle-aware potential (:func:`~bcnav_pipeline.nav.global_planner.window_goal_map`)
        of a window around ``pose`` and the target, kept until the next new target;
        :data:`~bcnav_pipeline.nav.dwa_kernel.NO_GOAL_POTENTIAL` (Euclidean) without a
        goal costmap."""
        if self._goal_costmap is None:
            return NO_GOAL_POTENTIAL
        key = (float(target_xy_m[0]), float(target_xy_m[1]))
        if self._potential_for != key:
            pose = np.asarray(pose, dtype=np.float64)
            target = np.array(key)
            lo = np.minimum(pose[:2], target) - _GOAL_MAP_MARGIN_M
            hi = np.maximum(pose[:2], target) + _GOAL_MAP_MARGIN_M
            goal_map = window_goal_map(self._goal_costmap, lo, hi, target, self.cost_weight)
            self._potential = GoalPotential(True, goal_map.potential_table,
                                            goal_map.costmap.lookup)
            self._potential_for = key
        return self._potential

    # -- control ----------------------------------------------------------------------------

    def command(
        self,
        pose: np.ndarray,
        velocity: tuple[float, float],
        waypoint_xy_m: np.ndarray,
        pass_through_m: float = 0.0,
    ) -> LocalCommand:
        """Velocities for this tick towards ``waypoint_xy_m`` from the executed ``velocity``;
        ``reached`` within ``goal_tolerance_m`` (zero command), ``blocked`` when no admissible
        motion remains. ``pass_through_m`` > 0: an intermediate waypoint
        (:meth:`scoring_target`); ``reached`` still refers to the waypoint itself."""
        pose = np.asarray(pose, dtype=np.float64)
        waypoint = np.asarray(waypoint_xy_m, dtype=np.float64)[:2]
        x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
        if math.hypot(waypoint[0] - x, waypoint[1] - y) <= self.params.goal_tolerance_m:
            return LocalCommand(0.0, 0.0, "reached")
        target = self.scoring_target(pose, waypoint, pass_through_m)
        sample, v_mps, omega_radps = dwa_kernel.score_tick(
            x, y, yaw, float(velocity[0]), float(velocity[1]), float(target[0]),
            float(target[1]), self.scorer, self.goal_potential(pose, target))
        if sample < 0:
            return LocalCommand(0.0, 0.0, "blocked")
        return LocalCommand(v_mps, omega_radps, "driving")
