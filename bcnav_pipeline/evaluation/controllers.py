"""What each method does at its decision points, behind two small interfaces.

* :class:`WaypointChooser` (``bc``, ``bc_pretrain_only``, ``bc_human_only``, ``bc_masked``,
  ``planner``, ``human_route``): at each decision, the stacked state and the pose -> a waypoint
  class; the local planner then drives there.
* :class:`VelocityController` (``bojarski``, ``pfeiffer``): at each control tick, the scan and
  the goal -> ``(v [m/s], omega [rad/s])``; they replace the local planner.

The policy-backed classes import torch lazily (through the policy object they are given). No
I/O here: the caller loads checkpoints.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from bcnav_pipeline.actions import class_to_world_waypoint
from bcnav_pipeline.config import ActionParams, NavParams
from bcnav_pipeline.constants import (
    OBS_BEARING_STACK,
    OBS_DISTANCE_STACK,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_LIDAR_STACK,
    OBS_SEMANTIC,
    OBS_SEMANTIC_STACK,
)
from bcnav_pipeline.features import StackedState, StateStack, encode_bearing, goal_features
from bcnav_pipeline.nav.costmap import INSCRIBED
from bcnav_pipeline.nav.global_planner import NoPathError, lookahead_point
from bcnav_pipeline.nav.stack import NavStack

if TYPE_CHECKING:
    from bcnav_pipeline.policies.policy import Policy


class WaypointChooser(Protocol):
    """At each decision, a waypoint class. ``pushes_and_chooses``: whether it also offers
    ``push_and_choose`` (the stack push and the choice in one compiled call)."""

    @property
    def pushes_and_chooses(self) -> bool: ...
    def reset(self) -> None: ...
    def choose(self, stacked: StackedState, pose: np.ndarray, goal_xy: np.ndarray) -> int: ...


class VelocityController(Protocol):
    """Commands for a batch of trials in lockstep, one row per trial. ``needs_semantic``:
    whether :meth:`commands` reads the semantic vector (else scans may skip its rays)."""

    @property
    def needs_semantic(self) -> bool: ...
    def reset(self, batch_size: int = 1) -> None: ...
    def keep(self, rows: np.ndarray) -> None: ...
    def commands(self, lidar_m: np.ndarray, semantic: np.ndarray | None, poses: np.ndarray,
                 goal_xy: np.ndarray) -> np.ndarray: ...


def stacked_columns(stacked: StackedState) -> dict[str, Any]:
    """A stacked state as a batch of one, in the dataset columns the bc processor reads."""
    import torch

    return {
        OBS_LIDAR_STACK: torch.from_numpy(stacked.f_l[None]),
        OBS_SEMANTIC_STACK: torch.from_numpy(stacked.f_c[None]),
        OBS_BEARING_STACK: torch.from_numpy(stacked.f_B[None]),
        OBS_DISTANCE_STACK: torch.from_numpy(stacked.f_D[None]),
    }


class PolicyChooser:
    """The bc model: the most probable waypoint class (``masked=False``), or, with
    ``masked=True`` (``bc_masked``, paper §5), the most probable class whose waypoint is not
    inside the inflated obstacles: costmap cost below INSCRIBED at the waypoint and the
    footprint free there when heading towards it. When no class is admissible (the robot is
    boxed in), the class whose waypoint pose has the largest footprint clearance, counted in
    ``fallback_choices``."""

    def __init__(self, policy: Policy, stack: NavStack, actions: ActionParams,
                 masked: bool = False, compiled: bool = True) -> None:
        self.policy = policy
        self.stack = stack
        self.actions = actions
        self.masked = masked
        self.masked_choices = 0
        self.fallback_choices = 0
        # the compiled one-state forward (a weight snapshot), when the policy has one
        self._kernel = policy.eval_kernel() if compiled else None

    @property
    def compiled(self) -> bool:
        """Whether scores come from the policy's compiled kernel (else its torch forward)."""
        return self._kernel is not None

    def reset(self) -> None:
        pass

    def scores(self, stacked: StackedState) -> np.ndarray:
        """Class logits, shape (L,)."""
        if self._kernel is not None:
            return self._kernel.logits(stacked.f_l, stacked.f_c, stacked.f_B, stacked.f_D)
        import torch

        policy = self.policy
        with torch.inference_mode():
            out = policy.eval_forward(*policy.processor.inputs(stacked_columns(stacked)))
        return out.reshape(-1).numpy()

    @property
    def pushes_and_chooses(self) -> bool:
        """Whether :meth:`push_and_choose` is available (a compiled kernel, not masked)."""
        return self._kernel is not None and not self.masked

    def push_and_choose(self, stack: StateStack, lidar_m: np.ndarray, semantic: np.ndarray,
                        bearing_rad: float, distance_m: float) -> int:
        """``choose(stack.push(State(...)), ...)`` in one compiled call (the kernel's
        :meth:`~bcnav_pipeline.policies.bc.eval_kernel_bc.BCEvalKernel.push_and_choose`);
        only where :attr:`pushes_and_chooses`."""
        assert self.pushes_and_chooses
        return self._kernel.push_and_choose(stack, lidar_m, semantic, bearing_rad, distance_m)

    def _waypoint_pose(self, cls: int, pose: np.ndarray) -> np.ndarray:
        wp = class_to_world_waypoint(cls, pose, self.actions)
        return np.array([wp[0], wp[1], math.atan2(wp[1] - pose[1], wp[0] - pose[0])])

    def admissible(self, cls: int, pose: np.ndarray) -> bool:
        """The waypoint of ``cls`` is outside the inflated obstacles (see the class doc)."""
        wp = self._waypoint_pose(cls, pose)
        if int(self.stack.costmap.cost_at(wp[:2])) >= INSCRIBED:
            return False
        return self.stack.local_planner.is_pose_free(wp)

    def choose(self, stacked: StackedState, pose: np.ndarray, goal_xy: np.ndarray) -> int:
        scores = self.scores(stacked)
        best = int(np.argmax(scores))
        if not self.masked:
            return best
        for cls in (int(c) for c in np.argsort(-scores, kind="stable")):
            if self.admissible(cls, pose):
                self.masked_choices += int(cls != best)
                return cls
        clearance = [float(self.stack.local_planner.footprint_clearance_m(
            self._waypoint_pose(c, pose))) for c in range(len(scores))]
        self.fallback_choices += 1
        return int(np.argmax(clearance))


class PlannerChooser:
    """The classical stack alone (reference row): the planner demonstrator's choice (paper
    §3.4.1): first global-plan point ``lookahead_m`` ahead, nearest free waypoint class.

    With ``route_xy_m`` (a path (T, 2)), that fixed route stands in for the global plan: the
    ``human_route`` reference follows the average held-out human demonstration this way."""

    pushes_and_chooses = False

    def __init__(self, stack: NavStack, nav: NavParams, actions: ActionParams,
                 route_xy_m: np.ndarray | None = None) -> None:
        self.stack = stack
        self.nav = nav
        self.actions = actions
        self.route_xy_m = None if route_xy_m is None else np.asarray(route_xy_m, np.float64)

    def reset(self) -> None:
        pass

    def choose(self, stacked: StackedState, pose: np.ndarray, goal_xy: np.ndarray) -> int:
        from bcnav_pipeline.demos.planner import choose_class

        if self.route_xy_m is not None:
            path = self.route_xy_m
        else:
            try:
                path = self.stack.global_planner.plan(pose[:2], goal_xy)
            except NoPathError:
                return self.actions.num_waypoints // 2
        subgoal = lookahead_point(path, pose[:2], self.nav.lookahead_m)
        cls, _ = choose_class(self.stack, pose, subgoal, self.actions)
        return cls


class PolicyVelocityController:
    """An end-to-end baseline at the control rate, for a batch of trials run in lockstep
    (one network forward per tick for all of them). Bojarski reads stacks of consecutive
    control frames (zero-initialised at the start of a trial); Pfeiffer the current lidar and
    the goal (bearing, distance)."""

    def __init__(self, policy: Policy, num_beams: int, bearing_bins: int = 20) -> None:
        self.policy = policy
        m = policy.config.frames_stacked() or 1
        self._frames = ControlFrames(m, num_beams, bearing_bins, policy.processor.input_keys)

    @property
    def needs_semantic(self) -> bool:
        """Whether the policy reads the semantic vector (else scans may skip its rays)."""
        return self._frames.needs_semantic

    def reset(self, batch_size: int = 1) -> None:
        """Start ``batch_size`` trials."""
        self._frames.reset(batch_size)

    def keep(self, rows: np.ndarray) -> None:
        """Go on with the trials in ``rows`` (indices into the current batch) only."""
        self._frames.keep(rows)

    def commands(self, lidar_m: np.ndarray, semantic: np.ndarray | None, poses: np.ndarray,
                 goal_xy: np.ndarray) -> np.ndarray:
        """``(B, 2)`` float64 ``(v [m/s], omega [rad/s])``, row b for the trial of row b of
        ``lidar_m`` / ``semantic`` ``(B, num_beams)`` and ``poses`` ``(B, 3)``."""
        out = self.policy.predict(self._frames.push(lidar_m, semantic, poses, goal_xy))
        return out.numpy().astype(np.float64).reshape(len(poses), -1)[:, :2]


class ControlFrames:
    """The columns a baseline's processor reads, kept up to date one control frame at a time,
    for a batch of trials (one row each).

    :meth:`push` returns the same dict until the batch changes (:meth:`reset`, :meth:`keep`):
    the current lidar (``OBS_LIDAR``), semantic vector (``OBS_SEMANTIC``) and goal
    ``[bearing, distance]`` (``OBS_GOAL``), and the
    :class:`~bcnav_pipeline.features.StateStack` stacks of the m latest frames
    (``OBS_*_STACK``); row b equals ``stacked_columns(stack_b.push(state_b))``. The tensors
    are views of numpy buffers updated in place, so a tick makes no new tensors, and only the
    columns in ``keys`` (a processor's ``input_keys``; empty: all) are kept.
    """

    def __init__(self, m: int, num_beams: int, bearing_bins: int,
                 keys: tuple[str, ...] = ()) -> None:
        if m < 1:
            raise ValueError("stack size m must be >= 1")
        self.num_beams = num_beams
        self.bearing_bins = bearing_bins
        shapes = {
            OBS_LIDAR: (num_beams,), OBS_SEMANTIC: (num_beams,), OBS_GOAL: (2,),
            OBS_LIDAR_STACK: (m, num_beams), OBS_SEMANTIC_STACK: (m, num_beams),
            OBS_BEARING_STACK: (m, bearing_bins), OBS_DISTANCE_STACK: (m,),
        }
        wanted = [k for k in shapes if k in keys] or list(shapes)
        self._shapes = {k: shapes[k] for k in wanted}
        self._needs_goal = any(k in self._shapes for k in
                               (OBS_GOAL, OBS_BEARING_STACK, OBS_DISTANCE_STACK))
        self.needs_semantic = any(k in self._shapes for k in (OBS_SEMANTIC, OBS_SEMANTIC_STACK))
        self.reset(1)

    def reset(self, batch_size: int = 1) -> None:
        """``batch_size`` rows, every frame zero (start of the trials)."""
        self._adopt({k: np.zeros((batch_size, *shape), dtype=np.float32)
                     for k, shape in self._shapes.items()})

    def keep(self, rows: np.ndarray) -> None:
        """Keep the rows at the indices ``rows``, in that order."""
        self._adopt({k: np.ascontiguousarray(b[np.asarray(rows, dtype=np.int64)])
                     for k, b in self._buffers.items()})

    def _adopt(self, buffers: dict[str, np.ndarray]) -> None:
        import torch

        self._buffers = buffers
        self.columns = {k: torch.from_numpy(b) for k, b in buffers.items()}

    def push(self, lidar_m: np.ndarray, semantic: np.ndarray | None, poses: np.ndarray,
             goal_xy: np.ndarray) -> dict[str, Any]:
        """Add each row's newest frame (stack slot 0; the oldest drops out) and return the
        columns: ``lidar_m`` and ``semantic`` ``(B, num_beams)``, ``poses`` ``(B, 3)``.
        ``semantic`` may be None when no kept column reads it (:attr:`needs_semantic`)."""
        batch = len(next(iter(self._buffers.values())))
        if semantic is None and self.needs_semantic:
            raise ValueError("this policy reads the semantic vector, but the scan has none")
        expected = (batch, self.num_beams)
        if np.shape(lidar_m) != expected or (semantic is not None and np.shape(semantic) != expected):
            raise ValueError(f"expected lidar and semantic of shape {expected}, got "
                             f"{np.shape(lidar_m)} and {np.shape(semantic)}")
        current = {OBS_LIDAR: lidar_m, OBS_SEMANTIC: semantic,
                   OBS_LIDAR_STACK: lidar_m, OBS_SEMANTIC_STACK: semantic}
        if self._needs_goal:
            goals = np.array([goal_features(pose, goal_xy) for pose in poses]).reshape(batch, 2)
            current[OBS_GOAL] = goals
            current[OBS_DISTANCE_STACK] = goals[:, 1]
            if OBS_BEARING_STACK in self._buffers:
                current[OBS_BEARING_STACK] = np.stack(
                    [encode_bearing(bearing, self.bearing_bins) for bearing in goals[:, 0]])
        for key, buffer in self._buffers.items():
            if key in _STACKS:
                buffer[:, 1:] = buffer[:, :-1]  # numpy copies overlapping slices safely
                buffer[:, 0] = current[key]
            else:
                buffer[:] = current[key]
        return self.columns


_STACKS = frozenset({OBS_LIDAR_STACK, OBS_SEMANTIC_STACK, OBS_BEARING_STACK, OBS_DISTANCE_STACK})
