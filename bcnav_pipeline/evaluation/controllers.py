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
from bcnav_pipeline.features import StackedState, StateStack, goal_features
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

    def reset(self) -> None:
        pass

    def scores(self, stacked: StackedState) -> np.ndarray:
        """Class logits, shape (L,)."""
        import torch

        policy = self.policy
        with torch.inference_mode():  # (~10-20 % cheaper than no_grad for this small model)
            out = policy.model(*policy.processor.inputs(stacked_columns(stacked)))
        return out.reshape(-1).numpy()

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
        self._stack = StateStack(m=m, num_beams=num_beams, bearing_bins=bearing_bins)

    def reset(self) -> None:
        self._stack.reset()

    def command(self, lidar_m: np.ndarray, semantic: np.ndarray, pose: np.ndarray,
                goal_xy: np.ndarray) -> tuple[float, float]:
        import torch

        from bcnav_pipeline.features import State

        bearing, distance = goal_features(pose, goal_xy)
        stacked = self._stack.push(State(lidar_m, semantic, bearing, distance))
        columns = stacked_columns(stacked)
        columns[OBS_LIDAR] = torch.from_numpy(np.asarray(lidar_m, dtype=np.float32)[None])
        columns[OBS_SEMANTIC] = torch.from_numpy(np.asarray(semantic, dtype=np.float32)[None])
        columns[OBS_GOAL] = torch.tensor([[bearing, distance]], dtype=torch.float32)
        out = self.policy.predict(columns).reshape(-1)
        return float(out[0]), float(out[1])

