"""Cost-to-go potential on an 8-connected grid, compiled (the local planner's goal map).

:func:`grid_potential` gives the same potential as :class:`~bcnav_pipeline.nav.global_planner.
GlobalPlanner`'s scipy Dijkstra over its sparse graph (same edge weights, same float64
additions), without building the graph: for the ~40x60-cell window the local planner plans its
goal distance on, once per waypoint, building the graph cost ~10x the search itself.

Why the values are bit-identical to scipy's: with positive weights, the final potential of a
cell is the minimum over its neighbours ``u`` of ``potential[u] + w(u, v)``, each term one IEEE
addition of the same two doubles, and a minimum does not depend on the order the candidates
are met. ``AVAILABLE`` is False without numba (the caller then uses scipy).
"""

from __future__ import annotations

import functools
import math

import numpy as np

try:  # numba is an optional accelerator
    from numba import njit

    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised only without numba
    AVAILABLE = False

    def njit(*_args, **_kwargs):  # type: ignore[no-redef]
        def wrap(fn):
            return fn
        return wrap

#: (dy, dx) of the 8 neighbours; the global planner's 4 undirected steps, both ways.
_STEPS = np.array([(0, 1), (1, 0), (1, 1), (1, -1), (0, -1), (-1, 0), (-1, -1), (-1, 1)],
                  dtype=np.int64)


@functools.lru_cache(maxsize=8)
def step_lengths_m(resolution_m: float) -> np.ndarray:
    """Length of each of the 8 steps [m], computed as the global planner computes it."""
    lengths = np.array([float(np.hypot(dx, dy)) * resolution_m for dy, dx in _STEPS])
    lengths.flags.writeable = False
    return lengths


@njit(cache=True, nogil=True)
def grid_potential(traversable: np.ndarray, weight: np.ndarray, steps: np.ndarray,
                   lengths_m: np.ndarray, source: int) -> np.ndarray:
    """Potential of every cell (flat, row-major; inf where unreachable or not traversable)
    from ``source`` (a traversable flat cell) over the traversable cells; the edge a-b of
    step ``d`` weighs ``lengths_m[d] * 0.5 * (weight[a] + weight[b])``.

    Dial's bucket queue (bucket width: the lightest possible edge, so a cell taken from a bucket
    is final up to rounding) with label correction: any cell whose potential improves is
    queued again, so the result is the exact fixed point ``p[v] = min_u p[u] + w(u, v)``,
    unique for positive weights and what Dijkstra computes (module docstring). The search runs
    on a copy of the grid with a one-cell untraversable border (no bounds tests).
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
    width = lengths_m.min() * weight.min()
    ring = math.ceil(lengths_m.max() * weight.max() / width) + 2
    head = np.full(ring, -1, dtype=np.int64)  # per bucket: its last entry (a stack)
    cap = 8 * (ny * nx) + 1
    nxt = np.empty(cap, dtype=np.int64)
    node = np.empty(cap, dtype=np.int64)
    key = np.empty(cap)
    dist = np.full(n, np.inf)
    start = (source // nx + 1) * px + source % nx + 1
    dist[start] = 0.0
    node[0], nxt[0], key[0], head[0] = start, -1, 0.0, 0
    entries = 1
    queued = 1
    bucket = 0
    while queued > 0:
        slot = bucket % ring
        e = head[slot]
        if e < 0:
            bucket += 1
            continue
        head[slot] = nxt[e]
        queued -= 1
        u = node[e]
        d = dist[u]
        if key[e] != d:  # stale: u was queued again with a lower potential
            continue
        wu = wpad[u]
        for k in range(n_steps):
            v = u + delta[k]
            if not trav[v]:
                continue
            nd = d + half[k] * (wu + wpad[v])
            if nd < dist[v]:
                dist[v] = nd
                if entries == cap:  # pragma: no cover - re-queues are few in practice
                    grown = 2 * cap
                    nxt2 = np.empty(grown, dtype=np.int64)
                    node2 = np.empty(grown, dtype=np.int64)
                    key2 = np.empty(grown)
                    nxt2[:cap], node2[:cap], key2[:cap] = nxt, node, key
                    nxt, node, key, cap = nxt2, node2, key2, grown
                b = max(int(nd / width), bucket)
                node[entries] = v
                key[entries] = nd
                nxt[entries] = head[b % ring]
                head[b % ring] = entries
                entries += 1
                queued += 1
    for iy in range(ny):
        for ix in range(nx):
            out[iy * nx + ix] = dist[(iy + 1) * px + ix + 1]
    return out


def potential(traversable: np.ndarray, weight: np.ndarray, resolution_m: float,
              source: int) -> np.ndarray:
    """:func:`grid_potential` with the global planner's steps (see the module docstring)."""
    if not math.isfinite(resolution_m) or resolution_m <= 0:
        raise ValueError(f"resolution_m must be positive, got {resolution_m}")
    return grid_potential(np.ascontiguousarray(traversable), np.ascontiguousarray(weight),
                          _STEPS, step_lengths_m(resolution_m), int(source))
