"""The berth metrics: how close a path comes to target-labelled and to other obstacles, and on
which side it passes the targets. Pure numpy, no I/O.

* **target clearance** of a path: the least distance from the robot centre to the footprint of
  a target-labelled obstacle over the path [m] (inf in a world without targets);
* **other clearance**: the same for every other obstacle, walls included (does the robot hug
  ordinary obstacles to keep away from targets?);
* **passing side**: targets close enough together that the robot cannot pass between them
  (footprint gap below the robot's width) form one group; a path passes a group on the left
  (+1) or on the right (-1), read at the path point nearest the group. A reference path (the
  average held-out human demonstration) *passes* the groups it comes within
  :data:`PASS_RADIUS_M` of; :func:`same_side_counts` counts on how many of those a rollout
  keeps the reference's side.

Example::

    >>> import numpy as np
    >>> from bcnav_pipeline.worlds.model import Obstacle
    >>> box = Obstacle(name="b", label="crate", center_xy_m=(5.0, 0.0), size_xy_m=(1.0, 1.0))
    >>> passing_side(np.array([[0.0, -2.0], [10.0, -2.0]]), (box,))
    1
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bcnav_pipeline.worlds.geometry import (
    closest_points_on_obstacle_m,
    distance_to_obstacle_m,
    distance_to_obstacles_m,
    obstacle_groups,
)
from bcnav_pipeline.worlds.model import Obstacle, World

#: A reference path passes a target group it comes this close to [m].
PASS_RADIUS_M = 3.0
#: The path's direction at a point is read over this stretch of path on either side [m].
TANGENT_HALF_WINDOW_M = 0.5


@dataclass(frozen=True)
class PathClearance:
    """Least distances of a path to the two kinds of obstacles [m]."""

    target_m: float
    other_m: float


def path_clearance(world: World, xy_m: np.ndarray) -> PathClearance:
    """Target and other clearance of the path ``xy_m`` (T, 2) in ``world``."""
    xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
    targets = world.target_obstacles()
    others = tuple(o for o in world.obstacles if o not in targets)

    def least(obstacles: tuple[Obstacle, ...]) -> float:
        return float(distance_to_obstacles_m(xy, obstacles).min()) if obstacles and len(xy) \
            else math.inf

    return PathClearance(target_m=least(targets), other_m=least(others))


def target_groups(world: World, robot_width_m: float) -> list[tuple[Obstacle, ...]]:
    """The world's target-labelled obstacles in groups the robot cannot pass between."""
    return obstacle_groups(world.target_obstacles(), robot_width_m)


def _distance_to_group(xy: np.ndarray, group: tuple[Obstacle, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Distance (T,) to the group and the nearest group point (T, 2)."""
    dist = np.full(len(xy), np.inf)
    nearest = xy.copy()
    for obstacle in group:
        d = distance_to_obstacle_m(xy, obstacle)
        closer = d < dist
        dist[closer] = d[closer]
        nearest[closer] = closest_points_on_obstacle_m(xy[closer], obstacle)
    return dist, nearest


def passing_side(xy_m: np.ndarray, group: tuple[Obstacle, ...]) -> int:
    """+1 if the path passes ``group`` with it on the left, -1 on the right (module docstring);
    0 for a path of fewer than two distinct points."""
    xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))]) if len(xy) else xy
    if len(xy) < 2 or arc[-1] <= 0.0:
        return 0
    dist, nearest = _distance_to_group(xy, group)
    i = int(np.argmin(dist))
    lo = int(np.searchsorted(arc, arc[i] - TANGENT_HALF_WINDOW_M, side="left"))
    hi = int(np.searchsorted(arc, arc[i] + TANGENT_HALF_WINDOW_M, side="right")) - 1
    lo, hi = min(lo, i), max(hi, i)
    if hi == lo:
        lo, hi = max(i - 1, 0), min(i + 1, len(xy) - 1)
    tangent = xy[hi] - xy[lo]
    toward = nearest[i] - xy[i]
    cross = float(tangent[0] * toward[1] - tangent[1] * toward[0])
    return 1 if cross >= 0.0 else -1


def passed_groups(reference_xy_m: np.ndarray, groups: list[tuple[Obstacle, ...]],
                  pass_radius_m: float = PASS_RADIUS_M) -> list[tuple[tuple[Obstacle, ...], int]]:
    """The groups the reference path comes within ``pass_radius_m`` of, with its side of each."""
    ref = np.asarray(reference_xy_m, dtype=np.float64).reshape(-1, 2)
    out = []
    for group in groups:
        if len(ref) and float(distance_to_obstacles_m(ref, group).min()) <= pass_radius_m:
            side = passing_side(ref, group)
            if side:
                out.append((group, side))
    return out


def same_side_counts(path_xy_m: np.ndarray, passed: list[tuple[tuple[Obstacle, ...], int]]
                     ) -> tuple[int, int]:
    """(groups the reference passes, of those the ones ``path_xy_m`` passes on the same side)."""
    same = sum(int(passing_side(path_xy_m, group) == side) for group, side in passed)
    return len(passed), same
