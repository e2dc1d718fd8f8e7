"""2-D geometry of a world's obstacle footprints: distances and a fast robot-footprint
collision test. Pure Python/numpy (no pybullet), so nav/ and tests can use it too.

All obstacles are treated as infinitely tall prisms (boxes, possibly rotated, and cylinders):
the robot collides with anything whose footprint overlaps its own, whatever the height.
The robot footprint is a ``length_m x width_m`` rectangle centred on the pose, long axis
along the heading.
"""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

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


@dataclass(frozen=True)
class _Box:
    cx: float
    cy: float
    c: float
    s: float
    hx: float
    hy: float


@dataclass(frozen=True)
class _Circle:
    cx: float
    cy: float
    r: float


class FootprintCollisionChecker:
    """Exact oriented-rectangle test of the robot footprint against every obstacle footprint.

    A uniform grid (``cell_m``) lists, per cell, the obstacles whose bounding box grown by the
    footprint's circumscribed radius touches the cell, so a query tests only a few obstacles.
    Touching counts as a collision. ``padding_m`` grows the footprint on every side.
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
        self._shapes: list[_Box | _Circle] = []
        self._grid: dict[tuple[int, int], list[int]] = defaultdict(list)
        for index, obstacle in enumerate(obstacles):
            cx, cy = obstacle.center_xy_m
            if obstacle.shape == "cylinder":
                assert obstacle.radius_m is not None
                shape: _Box | _Circle = _Circle(cx, cy, obstacle.radius_m)
                ex = ey = obstacle.radius_m
            else:
                hx, hy = obstacle.half_extents_xy_m()
                c, s = math.cos(obstacle.yaw_rad), math.sin(obstacle.yaw_rad)
                shape = _Box(cx, cy, c, s, hx, hy)
                ex = abs(c) * hx + abs(s) * hy
                ey = abs(s) * hx + abs(c) * hy
            self._shapes.append(shape)
            i0 = math.floor((cx - ex - reach_m) / cell_m)
            i1 = math.floor((cx + ex + reach_m) / cell_m)
            j0 = math.floor((cy - ey - reach_m) / cell_m)
            j1 = math.floor((cy + ey + reach_m) / cell_m)
            for i in range(i0, i1 + 1):
                for j in range(j0, j1 + 1):
                    self._grid[(i, j)].append(index)
        self._empty: list[int] = []

    @classmethod
    def for_world(
        cls, world: World, length_m: float, width_m: float, padding_m: float = 0.0
    ) -> FootprintCollisionChecker:
        return cls(world.obstacles, length_m, width_m, padding_m)

    def candidates(self, x_m: float, y_m: float) -> list[int]:
        """Indices of the obstacles that may touch a footprint centred at (x_m, y_m)."""
        key = (math.floor(x_m / self.cell_m), math.floor(y_m / self.cell_m))
        return self._grid.get(key, self._empty)

    def collides(self, x_m: float, y_m: float, yaw_rad: float) -> bool:
        """True if the footprint at this pose touches or overlaps any obstacle."""
        return self.first_hit(x_m, y_m, yaw_rad) >= 0

    def first_hit(self, x_m: float, y_m: float, yaw_rad: float) -> int:
        """Index (into the obstacle tuple) of an obstacle hit at this pose, or -1."""
        cands = self.candidates(x_m, y_m)
        if not cands:
            return -1
        a, b = self.half_length_m, self.half_width_m
        c1, s1 = math.cos(yaw_rad), math.sin(yaw_rad)
        for index in cands:
            shape = self._shapes[index]
            dx, dy = shape.cx - x_m, shape.cy - y_m
            if isinstance(shape, _Circle):
                lx = dx * c1 + dy * s1
                ly = -dx * s1 + dy * c1
                qx = a if lx > a else (max(lx, -a))
                qy = b if ly > b else (max(ly, -b))
                if (lx - qx) ** 2 + (ly - qy) ** 2 <= shape.r * shape.r:
                    return index
                continue
            c2, s2, hx, hy = shape.c, shape.s, shape.hx, shape.hy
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


# ---------------------------------------------------------------------------------------------
# The same collision test as flat arrays, for compiled loops (numba; see
# bcnav_pipeline/evaluation/compiled_drive.py)
# ---------------------------------------------------------------------------------------------

CIRCLE_SHAPE = 0
BOX_SHAPE = 1


@dataclass(frozen=True)
class CheckerArrays:
    """:class:`FootprintCollisionChecker` as arrays.

    Attributes:
        footprint: ``[half_length_m, half_width_m, cell_m]``.
        grid_origin: ``[i0, j0, ni, nj]``: the cell keys ``(i, j)`` of the checker's grid span
            ``i0 <= i < i0 + ni``, ``j0 <= j < j0 + nj`` (any other key has no candidates).
        cell_start: ``(ni * nj + 1,)`` CSR offsets into ``cell_items`` per cell ``(i - i0) * nj
            + (j - j0)``.
        cell_items: obstacle indices, cell after cell, in the checker's candidate order.
        shapes: ``(n, 7)`` per obstacle ``[kind, cx, cy, c, s, hx, hy]`` (circles: ``hx`` is the
            radius; ``kind`` is CIRCLE_SHAPE or BOX_SHAPE).
    """

    footprint: np.ndarray
    grid_origin: np.ndarray
    cell_start: np.ndarray
    cell_items: np.ndarray
    shapes: np.ndarray


def checker_arrays(checker: FootprintCollisionChecker) -> CheckerArrays:
    """The arrays of ``checker`` (same candidates, same tests)."""
    shapes = np.zeros((len(checker._shapes), 7))
    for index, shape in enumerate(checker._shapes):
        if isinstance(shape, _Circle):
            shapes[index] = (CIRCLE_SHAPE, shape.cx, shape.cy, 0.0, 0.0, shape.r, 0.0)
        else:
            shapes[index] = (BOX_SHAPE, shape.cx, shape.cy, shape.c, shape.s, shape.hx, shape.hy)
    keys = [key for key, items in checker._grid.items() if items]
    if keys:
        i0, j0 = min(k[0] for k in keys), min(k[1] for k in keys)
        ni, nj = max(k[0] for k in keys) - i0 + 1, max(k[1] for k in keys) - j0 + 1
    else:
        i0 = j0 = 0
        ni = nj = 0
    items: list[list[int]] = [[] for _ in range(ni * nj)]
    for (i, j), members in checker._grid.items():
        if members:  # (empty cells may lie outside the span)
            items[(i - i0) * nj + (j - j0)] = list(members)
    cell_start = np.zeros(ni * nj + 1, dtype=np.int64)
    np.cumsum([len(members) for members in items], out=cell_start[1:])
    flat = [index for members in items for index in members]
    return CheckerArrays(
        footprint=np.array([checker.half_length_m, checker.half_width_m, checker.cell_m]),
        grid_origin=np.array([i0, j0, ni, nj], dtype=np.int64),
        cell_start=cell_start,
        cell_items=np.asarray(flat, dtype=np.int64),
        shapes=shapes,
    )
