"""2-D geometry of a world's obstacle footprints: distances and a fast robot-footprint
collision test (compiled with numba). No pybullet, so nav/ and tests can use it too.

All obstacles are treated as infinitely tall prisms (boxes, possibly rotated, and cylinders):
the robot collides with anything whose footprint overlaps its own, whatever the height.
The robot footprint is a ``length_m x width_m`` rectangle centred on the pose, long axis
along the heading.
"""

from __future__ import annotations

import math
from collections import defaultdict
from typing import NamedTuple

import numpy as np
from numba import njit

from bcnav_pipeline.worlds.model import Obstacle, World


def box_corners_xy(
    center_xy: tuple[float, float], size_xy: tuple[float, float], yaw_rad: float
) -> np.ndarray:
    """Corners (4, 2) of a rotated rectangle, counter-clockwise."""
    hx, hy = size_xy[0] / 2.0, size_xy[1] / 2.0
    local = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return local @ np.array([[c, s], [-s, c]]) + np.asarray(center_xy, dtype=np.float64)


def obstacle_corners_xy(obstacle: Obstacle) -> np.ndarray:
    """Corners (4, 2) of a box obstacle's footprint."""
    if obstacle.shape != "box":
        raise ValueError(f"obstacle {obstacle.name!r} is a {obstacle.shape}, not a box")
    assert obstacle.size_xy_m is not None
    return box_corners_xy(obstacle.center_xy_m, obstacle.size_xy_m, obstacle.yaw_rad)


def footprint_corners_xy(pose_xyyaw: np.ndarray, length_m: float, width_m: float) -> np.ndarray:
    """Corners (4, 2) of the robot footprint at ``pose_xyyaw``."""
    x, y, yaw = (float(v) for v in pose_xyyaw)
    return box_corners_xy((x, y), (length_m, width_m), yaw)


def distance_to_obstacle_m(points_xy: np.ndarray, obstacle: Obstacle) -> np.ndarray:
    """Euclidean distance (N,) from points (N, 2) to an obstacle's footprint (0 inside)."""
    pts = np.atleast_2d(np.asarray(points_xy, dtype=np.float64))
    d = pts - np.asarray(obstacle.center_xy_m)
    if obstacle.shape == "cylinder":
        assert obstacle.radius_m is not None
        return np.maximum(np.hypot(d[:, 0], d[:, 1]) - obstacle.radius_m, 0.0)
    hx, hy = obstacle.half_extents_xy_m()
    c, s = math.cos(obstacle.yaw_rad), math.sin(obstacle.yaw_rad)
    lx = d[:, 0] * c + d[:, 1] * s
    ly = -d[:, 0] * s + d[:, 1] * c
    ex = np.maximum(np.abs(lx) - hx, 0.0)
    ey = np.maximum(np.abs(ly) - hy, 0.0)
    return np.hypot(ex, ey)


def closest_points_on_obstacle_m(points_xy: np.ndarray, obstacle: Obstacle) -> np.ndarray:
    """The nearest point (N, 2) of an obstacle's footprint to each point (N, 2); a point inside
    the footprint is its own nearest point."""
    pts = np.atleast_2d(np.asarray(points_xy, dtype=np.float64))
    centre = np.asarray(obstacle.center_xy_m, dtype=np.float64)
    d = pts - centre
    if obstacle.shape == "cylinder":
        assert obstacle.radius_m is not None
        norm = np.hypot(d[:, 0], d[:, 1])
        scale = np.where(norm > obstacle.radius_m, obstacle.radius_m / np.maximum(norm, 1e-12), 1.0)
        return centre + d * scale[:, None]
    hx, hy = obstacle.half_extents_xy_m()
    c, s = math.cos(obstacle.yaw_rad), math.sin(obstacle.yaw_rad)
    lx = np.clip(d[:, 0] * c + d[:, 1] * s, -hx, hx)
    ly = np.clip(-d[:, 0] * s + d[:, 1] * c, -hy, hy)
    return centre + np.stack([lx * c - ly * s, lx * s + ly * c], axis=1)


def distance_to_obstacles_m(points_xy: np.ndarray, obstacles: tuple[Obstacle, ...]) -> np.ndarray:
    """Distance (N,) from each point to the nearest obstacle footprint (inf if none)."""
    pts = np.atleast_2d(np.asarray(points_xy, dtype=np.float64))
    out = np.full(len(pts), np.inf)
    for obstacle in obstacles:
        out = np.minimum(out, distance_to_obstacle_m(pts, obstacle))
    return out


def _segment_points(a: np.ndarray, b: np.ndarray, step_m: float) -> np.ndarray:
    n = max(2, math.ceil(float(np.linalg.norm(b - a)) / step_m) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    return a + t * (b - a)


def _outline_points(obstacle: Obstacle, step_m: float) -> np.ndarray:
    if obstacle.shape == "cylinder":
        assert obstacle.radius_m is not None
        n = max(8, int(2 * math.pi * obstacle.radius_m / step_m))
        a = np.linspace(0, 2 * math.pi, n, endpoint=False)
        return np.asarray(obstacle.center_xy_m) + obstacle.radius_m * np.stack([np.cos(a), np.sin(a)], axis=1)
    corners = obstacle_corners_xy(obstacle)
    return np.concatenate([_segment_points(corners[i], corners[(i + 1) % 4], step_m) for i in range(4)])


def closest_points_xy(a: Obstacle, b: Obstacle, step_m: float = 0.02) -> tuple[float, np.ndarray, np.ndarray]:
    """Approximate footprint-to-footprint gap [m] (0 when touching or overlapping) and the two
    outline points realising it, accurate to about ``step_m`` (outline sampling)."""
    pa, pb = _outline_points(a, step_m), _outline_points(b, step_m)
    da, db = distance_to_obstacle_m(pa, b), distance_to_obstacle_m(pb, a)
    if da.min() <= db.min():
        near_a = pa[int(np.argmin(da))]
        near_b = pb[int(np.argmin(np.hypot(*(pb - near_a).T)))]
        return float(da.min()), near_a, near_b
    near_b = pb[int(np.argmin(db))]
    near_a = pa[int(np.argmin(np.hypot(*(pa - near_b).T)))]
    return float(db.min()), near_a, near_b


def gap_between_m(a: Obstacle, b: Obstacle, step_m: float = 0.02) -> float:
    """Approximate footprint-to-footprint gap [m] (0 when touching or overlapping)."""
    return closest_points_xy(a, b, step_m)[0]


def obstacle_groups(obstacles: tuple[Obstacle, ...], gap_m: float) -> list[tuple[Obstacle, ...]]:
    """``obstacles`` grouped so that two of them less than ``gap_m`` apart (footprint to
    footprint) share a group, e.g. a pile of touching crates; groups and members in input order."""
    parent = list(range(len(obstacles)))

    def root(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for i in range(len(obstacles)):
        for j in range(i + 1, len(obstacles)):
            if gap_between_m(obstacles[i], obstacles[j]) < gap_m:
                parent[root(j)] = root(i)
    groups: dict[int, list[Obstacle]] = {}
    for i, obstacle in enumerate(obstacles):
        groups.setdefault(root(i), []).append(obstacle)
    return [tuple(members) for members in groups.values()]


CIRCLE_SHAPE = 0
BOX_SHAPE = 1


class CheckerArrays(NamedTuple):
    """A :class:`FootprintCollisionChecker` as the arrays its compiled test reads.

    Attributes:
        footprint: ``[half_length_m, half_width_m, cell_m]``.
        grid_origin: ``[i0, j0, ni, nj]``: the cell keys ``(i, j) = floor((x, y) / cell_m)``
            with candidates span ``i0 <= i < i0 + ni``, ``j0 <= j < j0 + nj`` (any other cell
            has none).
        cell_start: ``(ni * nj + 1,)`` CSR offsets into ``cell_items`` per cell ``(i - i0) * nj
            + (j - j0)``.
        cell_items: obstacle indices, cell after cell, each cell's in obstacle order.
        shapes: ``(n, 7)`` per obstacle ``[kind, cx, cy, c, s, hx, hy]`` (``kind``
            CIRCLE_SHAPE or BOX_SHAPE; ``c, s``: cos and sin of a box's yaw; ``hx, hy``: its
            half extents; a circle's radius is ``hx``).
    """

    footprint: np.ndarray
    grid_origin: np.ndarray
    cell_start: np.ndarray
    cell_items: np.ndarray
    shapes: np.ndarray


class FootprintCollisionChecker:
    """Exact oriented-rectangle test of the robot footprint against every obstacle footprint.

    A uniform grid (``cell_m``) lists, per cell, the obstacles whose bounding box grown by the
    footprint's circumscribed radius touches the cell, so a query tests only a few obstacles
    (:func:`footprint_first_hit`, compiled; :attr:`arrays` is what it reads). Touching counts
    as a collision. ``padding_m`` grows the footprint on every side.
    """

    def __init__(
        self,
        obstacles: tuple[Obstacle, ...],
        length_m: float,
        width_m: float,
        padding_m: float = 0.0,
        cell_m: float = 2.0,
    ) -> None:
        self.half_length_m = length_m / 2.0 + padding_m
        self.half_width_m = width_m / 2.0 + padding_m
        self.cell_m = cell_m
        reach_m = math.hypot(self.half_length_m, self.half_width_m)
        shapes = np.zeros((len(obstacles), 7))
        grid: dict[tuple[int, int], list[int]] = defaultdict(list)
        for index, obstacle in enumerate(obstacles):
            cx, cy = obstacle.center_xy_m
            if obstacle.shape == "cylinder":
                assert obstacle.radius_m is not None
                shapes[index] = (CIRCLE_SHAPE, cx, cy, 0.0, 0.0, obstacle.radius_m, 0.0)
                ex = ey = obstacle.radius_m
            else:
                hx, hy = obstacle.half_extents_xy_m()
                c, s = math.cos(obstacle.yaw_rad), math.sin(obstacle.yaw_rad)
                shapes[index] = (BOX_SHAPE, cx, cy, c, s, hx, hy)
                ex = abs(c) * hx + abs(s) * hy
                ey = abs(s) * hx + abs(c) * hy
            i0 = math.floor((cx - ex - reach_m) / cell_m)
            i1 = math.floor((cx + ex + reach_m) / cell_m)
            j0 = math.floor((cy - ey - reach_m) / cell_m)
            j1 = math.floor((cy + ey + reach_m) / cell_m)
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    grid[(i, j)].append(index)
        self.arrays = _csr_arrays(grid, shapes, self.half_length_m, self.half_width_m, cell_m)

    @classmethod
    def for_world(
        cls, world: World, length_m: float, width_m: float, padding_m: float = 0.0
    ) -> FootprintCollisionChecker:
        return cls(world.obstacles, length_m, width_m, padding_m)

    def collides(self, x_m: float, y_m: float, yaw_rad: float) -> bool:
        """True if the footprint at this pose touches or overlaps any obstacle."""
        return self.first_hit(x_m, y_m, yaw_rad) >= 0

    def first_hit(self, x_m: float, y_m: float, yaw_rad: float) -> int:
        """Index (into the obstacle tuple) of an obstacle hit at this pose, or -1."""
        return int(footprint_first_hit(float(x_m), float(y_m), float(yaw_rad), self.arrays))


def _csr_arrays(grid: dict[tuple[int, int], list[int]], shapes: np.ndarray, half_length_m: float,
                half_width_m: float, cell_m: float) -> CheckerArrays:
    """The grid's candidate lists as one CSR table over the span of its cells."""
    if grid:
        i0, j0 = min(k[0] for k in grid), min(k[1] for k in grid)
        ni, nj = max(k[0] for k in grid) - i0 + 1, max(k[1] for k in grid) - j0 + 1
    else:
        i0 = j0 = ni = nj = 0
    items: list[list[int]] = [[] for _ in range(ni * nj)]
    for (i, j), members in grid.items():
        items[(i - i0) * nj + (j - j0)] = members
    cell_start = np.zeros(ni * nj + 1, dtype=np.int64)
    np.cumsum([len(members) for members in items], out=cell_start[1:])
    return CheckerArrays(
        footprint=np.array([half_length_m, half_width_m, cell_m]),
        grid_origin=np.array([i0, j0, ni, nj], dtype=np.int64),
        cell_start=cell_start,
        cell_items=np.asarray([index for members in items for index in members], dtype=np.int64),
        shapes=shapes,
    )


@njit(cache=True, nogil=True)
def _pymax(a: float, b: float) -> float:
    # Python's max(a, b): the first argument unless the second is strictly greater
    return b if b > a else a  # noqa: FURB136 (max(a, b) in numba may pick the other zero)


@njit(cache=True, nogil=True)
def footprint_first_hit(x: float, y: float, yaw: float, checker: CheckerArrays) -> int:
    """Index of an obstacle the footprint at ``(x, y, yaw)`` touches or overlaps, or -1: the
    first of the pose's grid cell in obstacle order. A circle is hit when its centre, in the
    footprint's frame, lies within its radius of the rectangle; a box by the separating-axis
    test on the four edge normals of the two rectangles."""
    a, b, cell_m = checker.footprint[0], checker.footprint[1], checker.footprint[2]
    grid, shapes = checker.grid_origin, checker.shapes
    i = math.floor(x / cell_m) - grid[0]
    j = math.floor(y / cell_m) - grid[1]
    if i < 0 or i >= grid[2] or j < 0 or j >= grid[3]:
        return -1
    cell = i * grid[3] + j
    c1, s1 = math.cos(yaw), math.sin(yaw)
    for n in range(checker.cell_start[cell], checker.cell_start[cell + 1]):
        index = checker.cell_items[n]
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


def sample_spawn_points(world: World, rng: np.random.Generator, n: int = 1) -> np.ndarray:
    """``n`` points (n, 2) drawn uniformly from the union of the world's spawn regions
    (a region is picked with probability proportional to its area)."""
    if not world.spawn_regions:
        raise ValueError(f"world {world.name!r} has no spawn regions")
    lo = np.array([r.min_xy_m for r in world.spawn_regions])
    hi = np.array([r.max_xy_m for r in world.spawn_regions])
    area = np.prod(hi - lo, axis=1)
    which = rng.choice(len(area), size=n, p=area / area.sum())
    return lo[which] + rng.uniform(size=(n, 2)) * (hi[which] - lo[which])
