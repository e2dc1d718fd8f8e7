"""2-D costmap of a world with Nav2-style inflation (nav2_costmap_2d ``InflationLayer``).

Grid layout: ``cost[iy, ix]``; cell ``(ix, iy)`` covers ``[ox + ix*res, ox + (ix+1)*res) x
[oy + iy*res, oy + (iy+1)*res)`` in the world frame, ``(ox, oy) = origin_xy_m`` (the world's
lower-left corner, (0, 0), for a whole-world map; a :meth:`Costmap.window` has its own). Values
follow Nav2 (uint8):

* ``LETHAL`` (254): a cell touched by an obstacle or the world's outer edge;
* ``INSCRIBED`` (253): the robot's centre here means a collision for some heading
  (distance to the nearest lethal cell <= inscribed radius);
* ``252 * exp(-scaling * (d - inscribed))`` for ``inscribed < d <= inflation radius``;
* 0 beyond.

Alongside the costs the costmap keeps ``clearance_m``, a conservative distance from each cell
point to the nearest obstacle [m] (the Euclidean distance transform less one cell diagonal,
which bounds both the rasterisation and the cell-lookup error), which the local planner uses for
footprint collision checks. Pure numpy/scipy, no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
from scipy import ndimage

from bcnav_pipeline.config import CostmapParams, RobotParams
from bcnav_pipeline.nav.footprint import Footprint
from bcnav_pipeline.worlds.model import Obstacle, World

LETHAL = 254
INSCRIBED = 253
MAX_NON_OBSTACLE = 252
FREE = 0


class GridLookup(NamedTuple):
    """:meth:`Costmap.flat_index`'s constants, for compiled lookups: a point ``(x, y)`` lies in
    cell ``(ix, iy) = floor(((x, y) - origin) * inv_resolution_per_m)``, flat index
    ``iy * nx + ix`` on the grid, the tables' sentinel ``nx * ny`` off it."""

    inv_resolution_per_m: float
    origin_x_m: float
    origin_y_m: float
    nx: int
    ny: int


@dataclass(frozen=True)
class Costmap:
    """A costmap grid with its geometry (see the module docstring for the layout)."""

    cost: np.ndarray  # (ny, nx) uint8
    clearance_m: np.ndarray  # (ny, nx) float32, conservative distance to the nearest obstacle
    distance_m: np.ndarray  # (ny, nx) float32, cell centre to nearest lethal cell centre
    resolution_m: float
    size_xy_m: tuple[float, float]
    origin_xy_m: tuple[float, float] = (0.0, 0.0)

    @property
    def shape(self) -> tuple[int, int]:
        return self.cost.shape  # type: ignore[return-value]

    def cell_of(self, xy_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Cell indices ``(ix, iy)`` of world points ``(..., 2)``, clipped into the grid."""
        xy = np.asarray(xy_m, dtype=np.float64)
        ny, nx = self.cost.shape
        ox, oy = self.origin_xy_m
        if xy.shape == (2,):  # one point (the goal map's, per decision): the same in scalars
            fx = (float(xy[0]) - ox) / self.resolution_m
            fy = (float(xy[1]) - oy) / self.resolution_m
            if math.isfinite(fx) and math.isfinite(fy) and max(abs(fx), abs(fy)) < 2.0**62:
                return (np.int64(min(max(math.floor(fx), 0), nx - 1)),
                        np.int64(min(max(math.floor(fy), 0), ny - 1)))
        ix = np.clip(np.floor((xy[..., 0] - ox) / self.resolution_m).astype(np.int64), 0, nx - 1)
        iy = np.clip(np.floor((xy[..., 1] - oy) / self.resolution_m).astype(np.int64), 0, ny - 1)
        return ix, iy

    def cell_center_m(self, ix: np.ndarray, iy: np.ndarray) -> np.ndarray:
        """World coordinates of cell centres, shape ``(..., 2)`` [m]."""
        ox, oy = self.origin_xy_m
        return np.stack(
            [ox + (np.asarray(ix) + 0.5) * self.resolution_m,
             oy + (np.asarray(iy) + 0.5) * self.resolution_m],
            axis=-1,
        )

    # Fast lookups for the hot path: flat tables with one extra sentinel entry for points off
    # the map (lethal cost, zero clearance, infinite distance).

    @cached_property
    def cost_table(self) -> np.ndarray:
        return np.append(self.cost.ravel(), np.uint8(LETHAL))

    @cached_property
    def clearance_table(self) -> np.ndarray:
        return np.append(self.clearance_m.ravel(), np.float32(0.0))

    @cached_property
    def lookup(self) -> GridLookup:
        ny, nx = self.cost.shape
        return GridLookup(1.0 / self.resolution_m, float(self.origin_xy_m[0]),
                          float(self.origin_xy_m[1]), int(nx), int(ny))

    def flat_index(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """Flat cell index of points (any shape); points off the map get the sentinel
        ``ny * nx`` (index the ``*_table`` arrays with it)."""
        ny, nx = self.cost.shape
        inv = 1.0 / self.resolution_m
        ox, oy = self.origin_xy_m
        # +1 then -1 turns truncation into floor for the whole range of negative coordinates.
        ix = ((np.asarray(x_m) - ox) * inv + 1.0).astype(np.int64) - 1
        iy = ((np.asarray(y_m) - oy) * inv + 1.0).astype(np.int64) - 1
        valid = (ix.astype(np.uint64) < nx) & (iy.astype(np.uint64) < ny)
        return np.where(valid, iy * nx + ix, ny * nx)

    def cost_at(self, xy_m: np.ndarray) -> np.ndarray:
        """Cost of the cells holding ``xy_m`` ``(..., 2)``; points off the map are lethal."""
        xy = np.asarray(xy_m, dtype=np.float64)
        ix, iy = self.cell_of(xy)
        cost = self.cost[iy, ix]
        return np.where(self.contains(xy), cost, LETHAL).astype(np.uint8)

    def clearance_at(self, xy_m: np.ndarray) -> np.ndarray:
        """Conservative obstacle clearance at ``xy_m`` ``(..., 2)`` [m]; 0 off the map."""
        xy = np.asarray(xy_m, dtype=np.float64)
        ix, iy = self.cell_of(xy)
        return np.where(self.contains(xy), self.clearance_m[iy, ix], 0.0)

    def contains(self, xy: np.ndarray) -> np.ndarray:
        """True for points ``(..., 2)`` on the map."""
        ox, oy = self.origin_xy_m
        return (
            (xy[..., 0] >= ox)
            & (xy[..., 1] >= oy)
            & (xy[..., 0] < ox + self.size_xy_m[0])
            & (xy[..., 1] < oy + self.size_xy_m[1])
        )

    def window(self, lo_xy_m: np.ndarray, hi_xy_m: np.ndarray) -> Costmap:
        """The sub-costmap of whole cells covering ``[lo, hi]`` (clipped to the map)."""
        ix0, iy0 = self.cell_of(np.asarray(lo_xy_m, dtype=np.float64))
        ix1, iy1 = self.cell_of(np.asarray(hi_xy_m, dtype=np.float64))
        return self.cells_window(int(ix0), int(iy0), int(ix1) + 1, int(iy1) + 1)

    def cells_window(self, ix0: int, iy0: int, ix1: int, iy1: int) -> Costmap:
        """The sub-costmap of cells ``[iy0:iy1, ix0:ix1]`` (views of this one's arrays)."""
        res = self.resolution_m
        ox, oy = self.origin_xy_m
        sl = (slice(iy0, iy1), slice(ix0, ix1))
        return Costmap(
            cost=self.cost[sl], clearance_m=self.clearance_m[sl], distance_m=self.distance_m[sl],
            resolution_m=res, size_xy_m=((ix1 - ix0) * res, (iy1 - iy0) * res),
            origin_xy_m=(ox + ix0 * res, oy + iy0 * res),
        )


def rasterize_obstacles(
    world: World, resolution_m: float, obstacles: tuple[Obstacle, ...] | None = None
) -> np.ndarray:
    """Boolean grid ``(ny, nx)``: True where a cell's square touches an obstacle.

    A cell is marked when its centre lies inside the obstacle grown by half a cell diagonal
    (``res/sqrt(2)``), so every obstacle point lies in a marked cell, whatever the obstacle's
    yaw, and walls thinner than a cell still mark a connected line. ``obstacles`` defaults to all of the
    world's obstacles.
    """
    width_m, depth_m = world.size_xy_m
    nx, ny = math.ceil(width_m / resolution_m), math.ceil(depth_m / resolution_m)
    grid = np.zeros((ny, nx), dtype=bool)
    grow_m = resolution_m / math.sqrt(2.0)
    for obstacle in world.obstacles if obstacles is None else obstacles:
        _mark_obstacle(grid, obstacle, resolution_m, grow_m)
    return grid


def _mark_obstacle(grid: np.ndarray, obstacle: Obstacle, res_m: float, grow_m: float) -> None:
    cx, cy = obstacle.center_xy_m
    hx, hy = obstacle.half_extents_xy_m()
    reach_m = math.hypot(hx, hy) + grow_m if obstacle.shape == "box" else hx + grow_m
    ny, nx = grid.shape
    ix0, ix1 = max(0, int((cx - reach_m) / res_m)), min(nx, int((cx + reach_m) / res_m) + 1)
    iy0, iy1 = max(0, int((cy - reach_m) / res_m)), min(ny, int((cy + reach_m) / res_m) + 1)
    if ix0 >= ix1 or iy0 >= iy1:
        return
    xs = (np.arange(ix0, ix1) + 0.5) * res_m - cx
    ys = (np.arange(iy0, iy1) + 0.5) * res_m - cy
    dx, dy = np.meshgrid(xs, ys)
    if obstacle.shape == "cylinder":
        inside = dx * dx + dy * dy <= (hx + grow_m) ** 2
    else:
        c, s = math.cos(obstacle.yaw_rad), math.sin(obstacle.yaw_rad)
        local_x = c * dx + s * dy
        local_y = -s * dx + c * dy
        inside = (np.abs(local_x) <= hx + grow_m) & (np.abs(local_y) <= hy + grow_m)
    grid[iy0:iy1, ix0:ix1] |= inside


def _distance_m(lethal: np.ndarray, resolution_m: float) -> np.ndarray:
    """Euclidean distance from each cell centre to the nearest lethal cell centre [m]."""
    if not lethal.any():
        return np.full(lethal.shape, np.inf)
    return ndimage.distance_transform_edt(~lethal) * resolution_m


def inflate(
    distance_m: np.ndarray,
    inscribed_radius_m: float,
    inflation_radius_m: float,
    cost_scaling_factor: float,
) -> np.ndarray:
    """Nav2 inflation cost (uint8) from a distance-to-obstacle field [m]."""
    cost = np.zeros(distance_m.shape, dtype=np.uint8)
    band = (distance_m > inscribed_radius_m) & (distance_m <= inflation_radius_m)
    excess_m = np.maximum(distance_m[band] - inscribed_radius_m, 0.0)
    decay = MAX_NON_OBSTACLE * np.exp(-cost_scaling_factor * excess_m)
    cost[band] = np.floor(decay).astype(np.uint8)
    cost[distance_m <= inscribed_radius_m] = INSCRIBED
    cost[distance_m <= 0.0] = LETHAL
    return cost


def build_costmap(
    world: World,
    params: CostmapParams,
    robot: RobotParams,
    resolution_m: float | None = None,
) -> Costmap:
    """The costmap of ``world`` (module docstring): obstacles and the outer edge are lethal.

    ``resolution_m`` overrides ``params.resolution_m`` (the global planner uses a coarser
    grid).
    """
    res_m = params.resolution_m if resolution_m is None else resolution_m
    footprint = Footprint.from_robot(robot)
    lethal = rasterize_obstacles(world, res_m)
    lethal[0, :] = lethal[-1, :] = True
    lethal[:, 0] = lethal[:, -1] = True
    distance_m = _distance_m(lethal, res_m)
    cost = inflate(
        distance_m, footprint.inscribed_radius_m, params.inflation_radius_m,
        params.cost_scaling_factor,
    )
    clearance_m = np.maximum(distance_m - math.sqrt(2.0) * res_m, 0.0).astype(np.float32)
    return Costmap(
        cost=cost,
        clearance_m=clearance_m,
        distance_m=np.minimum(distance_m, np.finfo(np.float32).max).astype(np.float32),
        resolution_m=res_m,
        size_xy_m=world.size_xy_m,
    )
