"""Does a world make sense for a robot footprint? Every task start and goal and every spawn
region must lie inside the world and in free space for the robot. Pure computation (no file
I/O): the loader runs it on every world it loads and puts the file name in front.

The footprint is a ``length_m x width_m`` rectangle centred on the pose, long axis along the
heading; touching an obstacle counts as overlapping it (as in
:class:`~bcnav_pipeline.worlds.geometry.FootprintCollisionChecker`). The rules:

* **Task start**: the footprint at ``start_xy_m`` and ``start_yaw_rad`` lies inside the world
  rectangle and overlaps no obstacle.
* **Task goal**: a goal is reached within a radius, at whatever heading, so the footprint must
  fit at the goal point for at least one heading: at one of the headings 0, 5, ..., 175 deg
  (a rectangle turned by 180 deg covers the same ground) it lies inside the world and overlaps
  no obstacle.
* **Spawn region**: random starts and goals are drawn uniformly from the regions, and a draw is
  kept only where the robot can stand at any heading (``nav/sampling.py``: clearance of the
  centre at least the footprint's circumscribed radius, plus the local planner's padding). So a
  region must lie wholly inside the world, and at least :data:`MIN_FREE_SPAWN_SHARE` of its
  area must be free in that sense (clearance above the circumscribed radius), judged at the
  centres of a grid of cells at most :data:`SPAWN_GRID_STEP_M` wide. A region that is mostly
  obstacle is a mistake in the file, and it would waste most of the draws made in it.
"""

from __future__ import annotations

import math

import numpy as np

from bcnav_pipeline.worlds.geometry import (
    FootprintCollisionChecker,
    distance_to_obstacle_m,
    footprint_corners_xy,
)
from bcnav_pipeline.worlds.model import SpawnRegion, World

GOAL_HEADINGS_RAD = tuple(math.radians(deg) for deg in range(0, 180, 5))
SPAWN_GRID_STEP_M = 0.1
MIN_FREE_SPAWN_SHARE = 0.5


def world_problems(world: World, length_m: float, width_m: float) -> list[str]:
    """Every way ``world`` breaks the rules above for a ``length_m x width_m`` robot, one line
    each, naming the task or spawn region (empty when the world makes sense)."""
    checker = FootprintCollisionChecker.for_world(world, length_m, width_m)
    robot = f"the {length_m:g} x {width_m:g} m robot footprint"
    problems = []
    for task_id, task in world.tasks.items():
        x, y = task.start_xy_m
        trouble = _pose_trouble(world, checker, length_m, width_m, x, y, task.start_yaw_rad)
        if trouble:
            problems.append(
                f"task {task_id!r}: start {_xy(task.start_xy_m)} at yaw "
                f"{task.start_yaw_rad:.3f} rad: {robot} {trouble}"
            )
        x, y = task.goal_xy_m
        if all(_pose_trouble(world, checker, length_m, width_m, x, y, yaw)
               for yaw in GOAL_HEADINGS_RAD):
            problems.append(
                f"task {task_id!r}: goal {_xy(task.goal_xy_m)}: {robot} fits at no heading "
                f"({_nearest_obstacle(world, x, y)})"
            )
    radius_m = math.hypot(length_m / 2.0, width_m / 2.0)
    for index, region in enumerate(world.spawn_regions):
        trouble = _region_trouble(world, region, radius_m)
        if trouble:
            problems.append(
                f"spawn_regions[{index}] {_xy(region.min_xy_m)}-{_xy(region.max_xy_m)}: {trouble}"
            )
    return problems


def _xy(point: tuple[float, float]) -> str:
    return f"({point[0]:g}, {point[1]:g})"


def _pose_trouble(
    world: World,
    checker: FootprintCollisionChecker,
    length_m: float,
    width_m: float,
    x_m: float,
    y_m: float,
    yaw_rad: float,
) -> str:
    """What is wrong with the footprint at this pose ('' when nothing is)."""
    corners = footprint_corners_xy(np.array([x_m, y_m, yaw_rad]), length_m, width_m)
    width, depth = world.size_xy_m
    beyond_m = max(
        float(-corners.min(axis=0).min()),
        float(corners[:, 0].max()) - width,
        float(corners[:, 1].max()) - depth,
    )
    if beyond_m > 0.0:
        return f"reaches {beyond_m:.2f} m beyond the world's edge"
    hit = checker.first_hit(x_m, y_m, yaw_rad)
    if hit >= 0:
        obstacle = world.obstacles[hit]
        gap_m = float(distance_to_obstacle_m(np.array([[x_m, y_m]]), obstacle)[0])
        if gap_m == 0.0:
            return f"stands inside obstacle {obstacle.name!r}"
        return f"overlaps obstacle {obstacle.name!r} (centre {gap_m:.2f} m from it)"
    return ""


def _nearest_obstacle(world: World, x_m: float, y_m: float) -> str:
    if not world.obstacles:
        return "it does not fit inside the world"
    gaps = [float(distance_to_obstacle_m(np.array([[x_m, y_m]]), o)[0]) for o in world.obstacles]
    nearest = int(np.argmin(gaps))
    name = world.obstacles[nearest].name
    if gaps[nearest] == 0.0:
        return f"the point lies inside obstacle {name!r}"
    return f"nearest obstacle {name!r}, {gaps[nearest]:.2f} m from the point"


def _region_trouble(world: World, region: SpawnRegion, radius_m: float) -> str:
    width, depth = world.size_xy_m
    (x0, y0), (x1, y1) = region.min_xy_m, region.max_xy_m
    if x0 < 0.0 or y0 < 0.0 or x1 > width or y1 > depth:
        return f"reaches outside the world (0..{width:g} x 0..{depth:g} m)"
    share = free_share(world, region, radius_m)
    if share < MIN_FREE_SPAWN_SHARE:
        return (
            f"only {100 * share:.0f}% of it has the {radius_m:.2f} m clearance the robot needs at "
            f"every heading; at least {100 * MIN_FREE_SPAWN_SHARE:.0f}% must"
        )
    return ""


def free_share(world: World, region: SpawnRegion, clearance_m: float) -> float:
    """Share of ``region`` (grid cell centres, cells at most SPAWN_GRID_STEP_M wide) farther
    than ``clearance_m`` from every obstacle."""
    (x0, y0), (x1, y1) = region.min_xy_m, region.max_xy_m
    nx = max(1, math.ceil((x1 - x0) / SPAWN_GRID_STEP_M))
    ny = max(1, math.ceil((y1 - y0) / SPAWN_GRID_STEP_M))
    xs = x0 + (np.arange(nx) + 0.5) * (x1 - x0) / nx
    ys = y0 + (np.arange(ny) + 0.5) * (y1 - y0) / ny
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    points = np.column_stack([gx.ravel(), gy.ravel()])
    free = np.ones(len(points), dtype=bool)
    for obstacle in world.obstacles:
        hx, hy = obstacle.half_extents_xy_m()
        reach_m = math.hypot(hx, hy) + clearance_m
        cx, cy = obstacle.center_xy_m
        if math.hypot(max(x0 - cx, 0.0, cx - x1), max(y0 - cy, 0.0, cy - y1)) > reach_m:
            continue  # too far from the region to matter
        free &= distance_to_obstacle_m(points, obstacle) > clearance_m
    return float(free.mean())
