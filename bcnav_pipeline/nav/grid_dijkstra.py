"""Cost-to-go potential on an 8-connected grid, compiled (the local planner's goal map).

:func:`grid_potential` gives the same potential as :class:`~bcnav_pipeline.nav.global_planner.
GlobalPlanner`'s scipy Dijkstra over its sparse graph (same edge weights, same float64
additions), without building the graph: the local planner plans its goal distance on a small
window, once per waypoint, where building a graph for scipy would cost far more than the
search.

Why the values are bit-identical to scipy's: with positive weights, Dijkstra's potential of a
cell is the minimum over its neighbours ``u`` of ``potential[u] + w(u, v)``, each term one IEEE
addition of the same two doubles, and a minimum does not depend on the order the candidates
are met. These equations have one solution (take the smallest cell where two solutions differ:
its best neighbour is smaller still, so agrees, and then so does the cell), so any search that
stops at a solution, here a label-correcting one, returns Dijkstra's floats.
``tests/test_nav_planners.py`` checks it against scipy on real windows.
:func:`goal_potential_table` adds the planner's traversability, weights and goal snapping, and
:func:`window_goal_potential_table` the window (the local planner's goal map,
:func:`~bcnav_pipeline.nav.global_planner.window_goal_map`).
"""

from __future__ import annotations

import functools

import numpy as np
from numba import njit

_INSCRIBED = 253  # costmap.INSCRIBED (not imported: costmap imports scipy.ndimage)
_MAX_NON_OBSTACLE = 252.0  # costmap.MAX_NON_OBSTACLE

#: (dy, dx) of the 8 neighbours; the global planner's 4 undirected steps, both ways.
STEPS = np.array([(0, 1), (1, 0), (1, 1), (1, -1), (0, -1), (-1, 0), (-1, -1), (-1, 1)],
                  dtype=np.int64)


@functools.lru_cache(maxsize=8)
def step_lengths_m(resolution_m: float) -> np.ndarray:
    """Length of each of the 8 steps [m], computed as the global planner computes it."""
    lengths = np.array([float(np.hypot(dx, dy)) * resolution_m for dy, dx in STEPS])
    lengths.flags.writeable = False
    return lengths


@njit(cache=True, nogil=True)
def grid_potential(traversable: np.ndarray, weight: np.ndarray, steps: np.ndarray,
                   lengths_m: np.ndarray, source: int) -> np.ndarray:
    """Potential of every cell (flat, row-major; inf where unreachable or not traversable)
    from ``source`` (a traversable flat cell) over the traversable cells; the edge a-b of
    step ``d`` weighs ``lengths_m[d] * 0.5 * (weight[a] + weight[b])``.

    Label correction with a FIFO queue (Bellman-Ford-Moore): a cell whose potential improves
    is queued unless it is queued already, until nothing improves. That ends at the fixed
    point ``p[v] = min_u p[u] + w(u, v)``, which for positive weights is unique and is what
    Dijkstra computes (module docstring); on these small grids a cell is taken from the queue
    about once or twice, far cheaper than a priority queue's bookkeeping. The grid gets a
    one-cell untraversable border, so neighbours need no bounds tests.
    """
    ny, nx = traversable.shape
    out = np.full(ny * nx, np.inf)
    if ny * nx == 0:
        return out
    px = nx + 2
    n = (ny + 2) * px
    trav = np.zeros(n, dtype=np.bool_)
    wpad = np.zeros(n)
    for iy in range(ny):
        for ix in range(nx):
            trav[(iy + 1) * px + ix + 1] = traversable[iy, ix]
            wpad[(iy + 1) * px + ix + 1] = weight[iy, ix]
    n_steps = steps.shape[0]
    delta = np.empty(n_steps, dtype=np.int64)
    half = np.empty(n_steps)
    for k in range(n_steps):
        delta[k] = steps[k, 0] * px + steps[k, 1]
        half[k] = lengths_m[k] * 0.5
    dist = np.full(n, np.inf)
    queued = np.zeros(n, dtype=np.bool_)
    queue = np.empty(n, dtype=np.int64)  # a ring: at most n cells are queued at once
    start = (source // nx + 1) * px + source % nx + 1
    dist[start] = 0.0
    queue[0] = start
    queued[start] = True
    head, tail, size = 0, 1, 1
    while size > 0:
        u = queue[head]
        head = head + 1 if head + 1 < n else 0
        size -= 1
        queued[u] = False
        d = dist[u]
        wu = wpad[u]
        for k in range(n_steps):
            v = u + delta[k]
            if not trav[v]:
                continue
            nd = d + half[k] * (wu + wpad[v])
            if nd < dist[v]:
                dist[v] = nd
                if not queued[v]:
                    queued[v] = True
                    queue[tail] = v
                    tail = tail + 1 if tail + 1 < n else 0
                    size += 1
    for iy in range(ny):
        for ix in range(nx):
            out[iy * nx + ix] = dist[(iy + 1) * px + ix + 1]
    return out


@njit(cache=True, nogil=True)
def goal_potential_table(cost: np.ndarray, distance_m: np.ndarray, cost_weight: float,
                         min_clearance_m: float, goal_cell: int, snap_cells: int,
                         steps: np.ndarray, lengths_m: np.ndarray) -> np.ndarray:
    """What ``GlobalPlanner(costmap, cost_weight, min_clearance_m)``'s ``set_goal`` then
    ``potential_table`` give, in one call: traversable cells (cost below
    INSCRIBED, ``distance_m >= min_clearance_m``), weights ``1 + cost_weight * cost / 252``,
    the goal cell or, when it is not traversable, the nearest traversable cell within
    ``snap_cells`` (the first of the closest in row-major order), then :func:`grid_potential`
    from it; flat, plus a trailing inf (all inf when there is no source)."""
    ny, nx = cost.shape
    traversable = np.empty((ny, nx), dtype=np.bool_)
    weight = np.empty((ny, nx))
    threshold = np.float32(min_clearance_m)
    for iy in range(ny):
        for ix in range(nx):
            c = cost[iy, ix]
            traversable[iy, ix] = c < _INSCRIBED and distance_m[iy, ix] >= threshold
            weight[iy, ix] = 1.0 + cost_weight * float(c) / _MAX_NON_OBSTACLE
    table = np.full(ny * nx + 1, np.inf)
    cx, cy = goal_cell % nx, goal_cell // nx
    source = -1
    if traversable[cy, cx]:
        source = goal_cell
    else:
        best_d2 = snap_cells * snap_cells + 1
        for y in range(max(0, cy - snap_cells), min(ny, cy + snap_cells + 1)):
            for x in range(max(0, cx - snap_cells), min(nx, cx + snap_cells + 1)):
                d2 = (x - cx) ** 2 + (y - cy) ** 2
                if traversable[y, x] and d2 < best_d2:
                    source, best_d2 = y * nx + x, d2
    if source >= 0:
        table[:ny * nx] = grid_potential(traversable, weight, steps, lengths_m, source)
    return table


@njit(cache=True, nogil=True)
def _clipped_cell(coord_m: float, origin_m: float, resolution_m: float, n: int) -> int:
    # Costmap.cell_of for one coordinate: floor((coord - origin) / res), clipped (in floats
    # first, so a far-off coordinate cannot overflow the conversion)
    cell = np.floor((coord_m - origin_m) / resolution_m)
    return 0 if cell < 0.0 else (n - 1 if cell > n - 1 else int(cell))


@njit(cache=True, nogil=True)
def window_goal_potential_table(cost: np.ndarray, distance_m: np.ndarray, resolution_m: float,
                                origin_x_m: float, origin_y_m: float, lo_x_m: float,
                                lo_y_m: float, hi_x_m: float, hi_y_m: float, goal_x_m: float,
                                goal_y_m: float, cost_weight: float, snap_cells: int,
                                steps: np.ndarray, lengths_m: np.ndarray
                                ) -> tuple[np.ndarray, int, int, int, int]:
    """:meth:`Costmap.window` of ``[lo, hi]`` on the costmap ``(cost, distance_m,
    resolution_m, origin)``, then :func:`goal_potential_table` of the goal's cell in that
    window (as ``GlobalPlanner.set_goal`` on the window finds it), in one call:
    ``(table, ix0, iy0, ix1, iy1)``, the window being cells ``[iy0:iy1, ix0:ix1]``, for
    finite coordinates."""
    ny, nx = cost.shape
    ix0 = _clipped_cell(lo_x_m, origin_x_m, resolution_m, nx)
    iy0 = _clipped_cell(lo_y_m, origin_y_m, resolution_m, ny)
    ix1 = _clipped_cell(hi_x_m, origin_x_m, resolution_m, nx) + 1
    iy1 = _clipped_cell(hi_y_m, origin_y_m, resolution_m, ny) + 1
    wnx, wny = ix1 - ix0, iy1 - iy0
    gix = _clipped_cell(goal_x_m, origin_x_m + ix0 * resolution_m, resolution_m, wnx)
    giy = _clipped_cell(goal_y_m, origin_y_m + iy0 * resolution_m, resolution_m, wny)
    table = goal_potential_table(cost[iy0:iy1, ix0:ix1], distance_m[iy0:iy1, ix0:ix1],
                                 cost_weight, 0.0, giy * wnx + gix, snap_cells, steps, lengths_m)
    return table, ix0, iy0, ix1, iy1
