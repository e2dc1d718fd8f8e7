"""Lateral corrective frames: a demonstration's decisions as seen from beside its path.

The ±45 deg corrective frames (:mod:`bcnav_pipeline.transforms.augment`, paper §4.2.1) show
the learner a heading it did not demonstrate and the turn back. They never show it a *place*
beside the demonstrated path, yet that is where a learner that follows the route a little too
tightly ends up: nearer an obstacle than the demonstrator ever was, with no demonstrated
decision there. A lateral frame is decision k observed from its pose shifted ``offset_m``
sideways (positive: to the robot's left), heading kept, labelled with the class whose
waypoint points from the shifted pose to where the demonstrated segment ended (decision
k + 1's pose): the decision that rejoins the demonstration, as the corrective frames' label
does for a heading. Unlike a rotation, a shift changes what the sensors see, so the frame's
lidar and semantic vector are scanned again at the shifted pose (a caller-supplied scan in
the demonstration's world); goal bearing and distance are recomputed from it. Not in the paper.

A lateral frame is left out (``valid`` False) for an episode's last decision (its segment end
is not a decision of the episode) and where the shifted footprint touches an obstacle.

Pure numpy; the world enters through the ``scan`` and ``collides`` callables.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from bcnav_pipeline.actions import nearest_class, robot_point_to_world, world_to_robot
from bcnav_pipeline.config import ActionParams
from bcnav_pipeline.features import goal_features
from bcnav_pipeline.transforms.augment import DecisionSamples

#: ``scan(pose_xyyaw) -> (lidar_m, semantic)`` at a world pose, each (B,)
ScanFn = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]
#: ``collides(pose_xyyaw) -> bool``: does the robot's footprint there touch an obstacle
CollidesFn = Callable[[np.ndarray], bool]


@dataclass(frozen=True)
class LateralFrames:
    """Every decision of an episode as observed from one sideways shift; ``valid`` (K,) bool
    marks the frames to train on (the others hold the unshifted decision's values)."""

    samples: DecisionSamples
    valid: np.ndarray


def shift_sideways(pose_xyyaw: np.ndarray, offset_m: float) -> np.ndarray:
    """Poses (K, 3) moved ``offset_m`` along their own left axis (negative: right), yaw kept.

    >>> shift_sideways(np.array([[1.0, 2.0, math.pi / 2]]), 0.5).round(6).tolist()
    [[0.5, 2.0, 1.570796]]
    """
    pose = np.array(pose_xyyaw, dtype=np.float64, copy=True).reshape(-1, 3)
    for k, (x_m, y_m, yaw_rad) in enumerate(pose.tolist()):
        pose[k, :2] = robot_point_to_world(0.0, offset_m, x_m, y_m, yaw_rad)
    return pose


def lateral_frames(
    samples: DecisionSamples,
    offset_m: float,
    goal_xy_m: tuple[float, float],
    actions: ActionParams,
    scan: ScanFn,
    collides: CollidesFn,
) -> LateralFrames:
    """Decision k of ``samples`` seen from ``offset_m`` to its left (module docstring).

    >>> s = DecisionSamples(np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0]]), np.ones((2, 4)),
    ...                     np.zeros((2, 4)), np.zeros(2), np.array([4.0, 2.0]), np.array([4, 4]))
    >>> f = lateral_frames(s, 0.9, (4.0, 0.0), ActionParams(),
    ...                    scan=lambda pose: (np.full(4, 2.0), np.zeros(4)),
    ...                    collides=lambda pose: False)
    >>> f.valid.tolist(), f.samples.action.tolist(), f.samples.pose_xyyaw[0].tolist()
    ([True, False], [3, 4], [0.0, 0.9, 0.0])
    >>> round(float(f.samples.bearing_rad[0]), 4), f.samples.lidar_m[0].tolist()
    (-0.2213, [2.0, 2.0, 2.0, 2.0])
    """
    k_total = len(samples)
    pose = shift_sideways(samples.pose_xyyaw, offset_m)
    lidar = np.array(samples.lidar_m, dtype=np.float64, copy=True)
    semantic = np.array(samples.semantic, dtype=np.float64, copy=True)
    bearing = np.array(samples.bearing_rad, dtype=np.float64, copy=True)
    distance = np.array(samples.distance_m, dtype=np.float64, copy=True)
    action = np.array(samples.action, dtype=np.int64, copy=True)
    valid = np.zeros(k_total, dtype=bool)
    goal = np.asarray(goal_xy_m, dtype=np.float64)
    for k in range(k_total - 1):
        if collides(pose[k]):
            continue
        lidar[k], semantic[k] = scan(pose[k])
        bearing[k], distance[k] = goal_features(pose[k], goal)
        segment_end_xy = samples.pose_xyyaw[k + 1, :2]
        action[k] = nearest_class(world_to_robot(segment_end_xy, pose[k]), actions)
        valid[k] = True
    pose[~valid] = np.asarray(samples.pose_xyyaw, dtype=np.float64)[~valid]
    shifted = DecisionSamples(pose_xyyaw=pose, lidar_m=lidar, semantic=semantic,
                              bearing_rad=bearing, distance_m=distance, action=action)
    return LateralFrames(samples=shifted, valid=valid)
