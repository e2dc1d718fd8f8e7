"""Global planner: cost-aware 8-connected grid search on a (coarse) costmap, NavFn-style.

Like ROS NavFn, the planner propagates a cost-to-go potential *from the goal* over the whole
grid (Dijkstra, scipy's compiled ``csgraph.dijkstra``) and extracts a plan for any start by
following the predecessor tree. The potential depends only on the goal and the static costmap,
so it is computed once per goal and cached: re-planning from a new pose (every decision of the
demonstrator) then costs only the path extraction (``bcnav bench nav --only plan`` times
both).

The planning grid (default 0.1 m, ``nav.global_planner.resolution_m``, coarser than the local
costmap) is built from the same world with the same inflation
(:func:`~bcnav_pipeline.nav.costmap.build_costmap` with ``resolution_m``), so the plan respects
the Nav2 cost semantics.

Edge cost between neighbouring cells a, b: ``length_m * (1 + cost_weight * (c_a + c_b) /
(2 * 252))``; cells with cost >= ``INSCRIBED``, or nearer than ``min_clearance_m`` to an
obstacle, are not traversable. ``min_clearance_m`` lets the stack keep the global plan out of
gaps the local planner's footprint check would refuse (see :class:`~bcnav_pipeline.nav.stack.
NavStack`). :func:`window_goal_map` gives the same potential on a small window, compiled (the
local planner's goal map). No I/O.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import dijkstra

from bcnav_pipeline.nav import grid_dijkstra
from bcnav_pipeline.nav.costmap import INSCRIBED, MAX_NON_OBSTACLE, Costmap

logger = logging.getLogger(__name__)

_NEIGHBOUR_STEPS = ((0, 1), (1, 0), (1, 1), (1, -1))  # (dy, dx); the graph is undirected
_NO_PREDECESSOR = -9999


class NoPathError(RuntimeError):
    """No traversable path joins the start and the goal."""


@dataclass
class GlobalPlanner:
    """Plans on ``costmap`` (a planning-resolution costmap) with a cached potential per goal."""

    costmap: Costmap
    cost_weight: float = 3.0
    min_clearance_m: float = 0.0
    _graph: sp.csr_matrix | None = field(default=None, init=False, repr=False)
    _goal_cell: int | None = field(default=None, init=False, repr=False)
    _potential: np.ndarray | None = field(default=None, init=False, repr=False)
    _predecessors: np.ndarray | None = field(default=None, init=False, repr=False)
    _potential_table: np.ndarray | None = field(default=None, init=False, repr=False)
    _source_cell: int | None = field(default=None, init=False, repr=False)

    def __post_init__(self) -> None:
        self._traversable = (self.costmap.cost < INSCRIBED) & (
            self.costmap.distance_m >= self.min_clearance_m
        )
        # Graph nodes are the traversable cells only (about half of a built-up world), with
        # both edge directions stored so Dijkstra runs in directed mode (no symmetrising per
        # call): together much cheaper than the plain full grid.
        self._nodes = np.flatnonzero(self._traversable.ravel())
        self._node_of = np.full(self._traversable.size, -1, dtype=np.int64)
        self._node_of[self._nodes] = np.arange(len(self._nodes))
        self._graph = self._build_graph()

    def _edge_weight_factors(self) -> np.ndarray:
        """Per cell: ``1 + cost_weight * cost / 252`` (an edge weighs its length times the
        mean of its two cells' factors)."""
        return 1.0 + self.cost_weight * self.costmap.cost.astype(np.float64) / MAX_NON_OBSTACLE

    def _build_graph(self) -> sp.csr_matrix:
        cost = self.costmap.cost
        ny, nx = cost.shape
        index = self._node_of.reshape(ny, nx)
        weight = self._edge_weight_factors()
        rows, cols, vals = [], [], []
        for dy, dx in _NEIGHBOUR_STEPS:
            a = (slice(0, ny - dy), slice(max(0, -dx), nx - max(0, dx)))
            b = (slice(dy, ny), slice(max(0, dx), nx + min(0, dx) if dx < 0 else nx))
            ok = self._traversable[a] & self._traversable[b]
            length_m = float(np.hypot(dx, dy)) * self.costmap.resolution_m
            w = (length_m * 0.5 * (weight[a] + weight[b]))[ok]
            rows += [index[a][ok], index[b][ok]]
            cols += [index[b][ok], index[a][ok]]
            vals += [w, w]
        n = len(self._nodes)
        return sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)
        )

    def _flat(self, xy_m: np.ndarray) -> int:
        ix, iy = self.costmap.cell_of(np.asarray(xy_m, dtype=np.float64))
        return int(iy) * self.costmap.shape[1] + int(ix)

    def _nearest_traversable(self, cell: int, radius_m: float) -> int | None:
        """``cell`` if traversable, else the nearest traversable cell within ``radius_m``."""
        if self._traversable.flat[cell]:
            return cell
        ny, nx = self.costmap.shape
        r = int(np.ceil(radius_m / self.costmap.resolution_m))
        cx, cy = cell % nx, cell // nx
        ys, xs = np.mgrid[max(0, cy - r):min(ny, cy + r + 1), max(0, cx - r):min(nx, cx + r + 1)]
        d2 = (xs - cx) ** 2 + (ys - cy) ** 2
        ok = self._traversable[ys, xs] & (d2 <= r * r)
        if not ok.any():
            return None
        k = int(np.argmin(np.where(ok, d2, np.iinfo(np.int64).max)))
        return int(ys.ravel()[k] * nx + xs.ravel()[k])

    def set_goal(self, goal_xy_m: np.ndarray, snap_radius_m: float = 0.5) -> None:
        """Compute (or reuse) the cost-to-go potential of ``goal_xy_m``. A goal in a
        non-traversable cell snaps to the nearest traversable one within ``snap_radius_m``
        (none there: every potential is inf)."""
        goal_cell = self._flat(goal_xy_m)
        if goal_cell == self._goal_cell:
            return
        potential = np.full(self._traversable.size, np.inf)
        predecessors = np.full(self._traversable.size, _NO_PREDECESSOR, dtype=np.int64)
        source = self._nearest_traversable(goal_cell, snap_radius_m)
        if source is not None:
            assert self._graph is not None
            pot_nodes, pred_nodes = dijkstra(
                self._graph, directed=True, indices=int(self._node_of[source]),
                return_predecessors=True,
            )
            potential[self._nodes] = pot_nodes
            has_pred = pred_nodes >= 0
            predecessors[self._nodes[has_pred]] = self._nodes[pred_nodes[has_pred]]
        self._goal_cell, self._potential, self._predecessors = goal_cell, potential, predecessors
        self._source_cell = source
        self._potential_table = None

    def cost_to_go(self, xy_m: np.ndarray) -> float:
        """Potential [weighted m] of the cell holding ``xy_m`` (inf where unreachable)."""
        return float(self.potential_at(np.asarray(xy_m, dtype=np.float64)))

    def potential_at(self, xy_m: np.ndarray) -> np.ndarray:
        """Potential of the cells holding points ``(..., 2)``; inf off the map or unreachable."""
        if self._potential is None:
            raise RuntimeError("set_goal() first")
        xy = np.asarray(xy_m, dtype=np.float64)
        return self.potential_table[self.costmap.flat_index(xy[..., 0], xy[..., 1])]

    @property
    def potential_table(self) -> np.ndarray:
        """The potential per flat cell index plus a trailing inf for points off the map
        (index it with :meth:`Costmap.flat_index`)."""
        if self._potential is None:
            raise RuntimeError("set_goal() first")
        if self._potential_table is None:
            self._potential_table = np.append(self._potential, np.inf)
        return self._potential_table

    def plan(
        self, start_xy_m: np.ndarray, goal_xy_m: np.ndarray, snap_radius_m: float = 0.5
    ) -> np.ndarray:
        """Plan from ``start_xy_m`` to ``goal_xy_m``: cell centres, shape (N, 2) [m], the first
        one the start cell, the last exactly ``goal_xy_m``.

        A start in a non-traversable cell (e.g. the robot brushing an inflated wall) snaps to the
        reachable cell of lowest potential within ``snap_radius_m``. Raises NoPathError when
        nothing is reachable.
        """
        self.set_goal(goal_xy_m)
        assert self._potential is not None and self._predecessors is not None
        cell = self._reachable_start(np.asarray(start_xy_m, dtype=np.float64), snap_radius_m)
        if cell is None:
            raise NoPathError(
                f"no path from ({start_xy_m[0]:.2f}, {start_xy_m[1]:.2f}) to "
                f"({goal_xy_m[0]:.2f}, {goal_xy_m[1]:.2f})"
            )
        cells = [cell]
        pred = self._predecessors
        while cells[-1] != self._source_cell:
            cells.append(int(pred[cells[-1]]))
        flat = np.asarray(cells)
        nx = self.costmap.shape[1]
        path = self.costmap.cell_center_m(flat % nx, flat // nx)
        path[-1] = np.asarray(goal_xy_m, dtype=np.float64)[:2]
        return path

    def _reachable_start(self, start_xy: np.ndarray, snap_radius_m: float) -> int | None:
        assert self._potential is not None
        cell = self._flat(start_xy)
        if np.isfinite(self._potential[cell]):
            return cell
        ny, nx = self.costmap.shape
        r = int(np.ceil(snap_radius_m / self.costmap.resolution_m))
        cx, cy = cell % nx, cell // nx
        ys, xs = np.mgrid[max(0, cy - r):min(ny, cy + r + 1), max(0, cx - r):min(nx, cx + r + 1)]
        inside = (xs - cx) ** 2 + (ys - cy) ** 2 <= r * r
        flat = (ys * nx + xs)[inside]
        pot = self._potential[flat]
        if not np.isfinite(pot).any():
            return None
        return int(flat[int(np.argmin(pot))])


@dataclass(frozen=True)
class GoalMap:
    """A goal's cost-to-go potential on a (window) costmap: the local planner's goal map.
    ``potential_table`` holds one value per flat cell plus a trailing inf for points off the
    map (index it with ``costmap.flat_index``, or ``costmap.lookup`` in compiled code)."""

    costmap: Costmap
    potential_table: np.ndarray


def window_goal_map(costmap: Costmap, lo_xy_m: np.ndarray, hi_xy_m: np.ndarray,
                    goal_xy_m: np.ndarray, cost_weight: float,
                    snap_radius_m: float = 0.5) -> GoalMap:
    """The goal map of ``goal_xy_m`` on the window of whole cells covering ``[lo, hi]``
    (clipped to the map; a coordinate beyond the map's edge takes its edge cell): the
    potential ``GlobalPlanner(costmap.window(lo, hi), cost_weight)`` computes for the goal
    (snapped within ``snap_radius_m``), in one compiled call
    (:func:`grid_dijkstra.window_goal_potential_table`). Raises ValueError on a non-finite
    coordinate."""
    goal = np.asarray(goal_xy_m, dtype=np.float64)
    coords = (float(lo_xy_m[0]), float(lo_xy_m[1]), float(hi_xy_m[0]), float(hi_xy_m[1]),
              float(goal[0]), float(goal[1]))
    if not all(math.isfinite(c) for c in coords):
        raise ValueError(f"goal map window {coords[:4]} or goal {coords[4:]} is not finite")
    ox, oy = costmap.origin_xy_m
    table, ix0, iy0, ix1, iy1 = grid_dijkstra.window_goal_potential_table(
        costmap.cost, costmap.distance_m, float(costmap.resolution_m), float(ox), float(oy),
        *coords, float(cost_weight),
        math.ceil(snap_radius_m / costmap.resolution_m), grid_dijkstra.STEPS,
        grid_dijkstra.step_lengths_m(costmap.resolution_m))
    return GoalMap(costmap.cells_window(ix0, iy0, ix1, iy1), table)


def lookahead_point(path_xy_m: np.ndarray, position_xy_m: np.ndarray, lookahead_m: float
                    ) -> np.ndarray:
    """The first plan point, after the one nearest to ``position_xy_m``, at least
    ``lookahead_m`` (Euclidean) from it; the plan's last point (the goal) when none is that
    far (paper §3.4.1, Fig. 2B)."""
    path = np.asarray(path_xy_m, dtype=np.float64)
    dist = np.hypot(*(path - np.asarray(position_xy_m, dtype=np.float64)[:2]).T)
    nearest = int(np.argmin(dist))
    far = np.flatnonzero(dist[nearest:] >= lookahead_m)
    return path[nearest + far[0]] if len(far) else path[-1]
