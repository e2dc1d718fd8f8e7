"""What each method does at its decision points, behind two small interfaces.

* :class:`WaypointChooser` (``bc``, ``bc_pretrain_only``, ``bc_human_only``, ``bc_masked``,
  ``planner``): at each decision, the stacked state and the pose -> a waypoint class; the local
  planner then drives there.
* :class:`VelocityController` (``bojarski``, ``pfeiffer``): at each control tick, the scan and
  the goal -> ``(v [m/s], omega [rad/s])``; they replace the local planner.

The policy-backed classes import torch lazily (through the policy object they are given). No
I/O here: the caller loads checkpoints.
"""

from __future__ import annotations

import math
from typing import Any, Protocol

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


class WaypointChooser(Protocol):
    def reset(self) -> None: ...
    def choose(self, stacked: StackedState, pose: np.ndarray, goal_xy: np.ndarray) -> int: ...


class VelocityController(Protocol):
    def reset(self) -> None: ...
    def command(self, lidar_m: np.ndarray, semantic: np.ndarray, pose: np.ndarray,
                goal_xy: np.ndarray) -> tuple[float, float]: ...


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

    def __init__(self, policy: Any, stack: NavStack, actions: ActionParams,
                 masked: bool = False) -> None:
        self.policy = policy
        self.stack = stack
        self.actions = actions
        self.masked = masked
        self.masked_choices = 0
        self.fallback_choices = 0
        # the compiled one-state forward (a weight snapshot), when the policy has one
        make_kernel = getattr(policy, "eval_kernel", None)
        self._kernel = make_kernel() if make_kernel is not None else None

    def reset(self) -> None:
        pass

    def scores(self, stacked: StackedState) -> np.ndarray:
        """Class logits, shape (L,)."""
        if self._kernel is not None:
            return self._kernel.logits(stacked.f_l, stacked.f_c, stacked.f_B, stacked.f_D)
        import torch

        policy = self.policy
        # a Policy's eval-mode forward without per-call mode switching; else any ``model``
        forward = getattr(policy, "eval_forward", None) or policy.model
        with torch.inference_mode():  # (~10-20 % cheaper than no_grad for this small model)
            out = forward(*policy.processor.inputs(stacked_columns(stacked)))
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
    §3.4.1): first global-plan point ``lookahead_m`` ahead, nearest free waypoint class."""

    def __init__(self, stack: NavStack, nav: NavParams, actions: ActionParams) -> None:
        self.stack = stack
        self.nav = nav
        self.actions = actions

    def reset(self) -> None:
        pass

    def choose(self, stacked: StackedState, pose: np.ndarray, goal_xy: np.ndarray) -> int:
        from bcnav_pipeline.demos.planner import choose_class

        try:
            path = self.stack.global_planner.plan(pose[:2], goal_xy)
        except NoPathError:
            return self.actions.num_waypoints // 2
        subgoal = lookahead_point(path, pose[:2], self.nav.lookahead_m)
        cls, _ = choose_class(self.stack, pose, subgoal, self.actions)
        return cls


class PolicyVelocityController:
    """An end-to-end baseline at the control rate. Bojarski reads stacks of consecutive
    control frames (zero-initialised at the start of a trial); Pfeiffer the current lidar and
    the goal (bearing, distance)."""

    def __init__(self, policy: Any, num_beams: int, bearing_bins: int = 20) -> None:
        self.policy = policy
        m = int(getattr(policy.config, "stack_size", 1))
        self._frames = ControlFrames(m, num_beams, bearing_bins,
                                     getattr(policy.processor, "input_keys", ()))

    @property
    def needs_semantic(self) -> bool:
        """Whether the policy reads the semantic vector (else scans may skip its rays)."""
        return self._frames.needs_semantic

    def reset(self) -> None:
        self._frames.reset()

    def command(self, lidar_m: np.ndarray, semantic: np.ndarray | None, pose: np.ndarray,
                goal_xy: np.ndarray) -> tuple[float, float]:
        out = self.policy.predict(self._frames.push(lidar_m, semantic, pose, goal_xy))
        v, w = out.reshape(-1).tolist()[:2]
        return v, w


class ControlFrames:
    """The columns a baseline's processor reads, kept up to date one control frame at a time.

    :meth:`push` returns the same dict every time, a batch of one: the current lidar
    (``OBS_LIDAR``), semantic vector (``OBS_SEMANTIC``) and goal ``[bearing, distance]``
    (``OBS_GOAL``), and the :class:`~bcnav_pipeline.features.StateStack` stacks of the m
    latest frames (``OBS_*_STACK``), equal to ``stacked_columns(stack.push(state))``. The
    tensors are views of numpy buffers updated in place, so a tick makes no new tensors, and
    only the columns in ``keys`` (a processor's ``input_keys``; empty: all) are kept.
    """

    def __init__(self, m: int, num_beams: int, bearing_bins: int,
                 keys: tuple[str, ...] = ()) -> None:
        import torch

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
        self._buffers = {k: np.zeros((1, *shapes[k]), dtype=np.float32) for k in wanted}
        self.columns = {k: torch.from_numpy(b) for k, b in self._buffers.items()}
        self._needs_goal = any(k in self._buffers for k in
                               (OBS_GOAL, OBS_BEARING_STACK, OBS_DISTANCE_STACK))
        self.needs_semantic = any(k in self._buffers for k in (OBS_SEMANTIC, OBS_SEMANTIC_STACK))

    def reset(self) -> None:
        """Zero every frame (start of a trial)."""
        for buffer in self._buffers.values():
            buffer.fill(0.0)

    def push(self, lidar_m: np.ndarray, semantic: np.ndarray | None, pose: np.ndarray,
             goal_xy: np.ndarray) -> dict[str, Any]:
        """Add the newest frame (stack slot 0; the oldest drops out) and return the columns.
        ``semantic`` may be None when no kept column reads it (:attr:`needs_semantic`)."""
        if semantic is None and self.needs_semantic:
            raise ValueError("this policy reads the semantic vector, but the scan has none")
        if np.shape(lidar_m) != (self.num_beams,) or (
                semantic is not None and np.shape(semantic) != (self.num_beams,)):
            raise ValueError(f"expected lidar and semantic of shape ({self.num_beams},), got "
                             f"{np.shape(lidar_m)} and {np.shape(semantic)}")
        current = {OBS_LIDAR: lidar_m, OBS_SEMANTIC: semantic,
                   OBS_LIDAR_STACK: lidar_m, OBS_SEMANTIC_STACK: semantic}
        if self._needs_goal:
            bearing, distance = goal_features(pose, goal_xy)
            current[OBS_GOAL] = (bearing, distance)
            current[OBS_DISTANCE_STACK] = distance
            if OBS_BEARING_STACK in self._buffers:
                current[OBS_BEARING_STACK] = encode_bearing(bearing, self.bearing_bins)
        for key, buffer in self._buffers.items():
            if key in _STACKS:
                buffer[0, 1:] = buffer[0, :-1]  # numpy copies overlapping slices safely
                buffer[0, 0] = current[key]
            else:
                buffer[0] = current[key]
        return self.columns


_STACKS = frozenset({OBS_LIDAR_STACK, OBS_SEMANTIC_STACK, OBS_BEARING_STACK, OBS_DISTANCE_STACK})
