"""The DWA local planner's per-tick scoring, compiled (numba).

:func:`score_tick` samples the dynamic window, rolls out every sampled ``(v, omega)`` arc,
looks up footprint clearance, goal distance and cost, and returns the chosen command, in one
compiled loop (the score is described in :mod:`bcnav_pipeline.nav.local_planner`). It reads two
named structures: :class:`DWAScorer`, what is fixed for a planner on its costmap
(:attr:`DWAPlanner.scorer`), and :class:`GoalPotential`, the scoring target's goal map.

It computes what the readable numpy reference ``tests/oracles/dwa_scoring.py`` computes,
operation by operation (same formulas, same float32 comparisons, first minimum on ties), so both
give identical commands (``tests/test_nav_dwa_kernel.py``), but leaves out work whose result
cannot change the choice: lookups bounded by the clearance field (:func:`clearance_bounds`) and
the heading term of arcs whose score without it is already too high.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bcnav_pipeline.nav.costmap import GridLookup

BLOCKED = -1
NO_MOVE = -2
_SKIP_MARGIN_M = 1e-6  # rounding margin of the lookup-skipping bounds [m]
# the longest octile (8-connected) path between two cells over their straight distance
_OCTILE_PER_EUCLID = math.sqrt(4.0 - 2.0 * math.sqrt(2.0))


class DWAScorer(NamedTuple):
    """What :func:`score_tick` reads that is fixed for a planner on its costmap."""

    # the dynamic window: what the limits allow within one control period
    control_dt_s: float
    max_speed_mps: float
    max_reverse_speed_mps: float
    max_yaw_rate_radps: float
    max_accel_mps2: float
    max_yaw_accel_radps2: float
    linear_grid: np.ndarray  # (S,) each sample's place between the window's v bounds, 0..1
    angular_grid: np.ndarray  # (S,) its place between the omega bounds, -1..1
    angular_samples: int  # omega samples per v sample (the grids repeat them for every v)
    # the arcs and the footprint's covering circles
    rollout_t_s: np.ndarray  # (K,) 0, dt, ..., the rollout horizon
    circle_offsets_m: np.ndarray  # (C,) x offsets of the circles in the robot frame
    centre_circle: int  # the circle at the robot's origin (its cell gives the cost), -1: none
    circle_radius_m: float
    required_clearance_m: float  # circle radius + padding
    # the costmap: Costmap.clearance_table, cost_table, lookup; clearance_bounds
    clearance_table: np.ndarray
    cost_table: np.ndarray
    grid: GridLookup
    lip: float
    zero_cost_m: float
    # the score
    goal_tolerance_m: float
    path_distance_bias: float
    heading_bias: float
    obstacle_cost_bias: float
    stuck_speed_mps: float  # a command slower than this in v and omega does not move


class GoalPotential(NamedTuple):
    """A scoring target's goal map as :func:`score_tick` reads it: the cost-to-go per flat cell
    of a window (plus a trailing inf) and the window's lookup; ``active`` False: the goal
    distance is Euclidean."""

    active: bool
    table: np.ndarray
    grid: GridLookup


NO_GOAL_POTENTIAL = GoalPotential(False, np.full(1, np.inf), GridLookup(1.0, 0.0, 0.0, 0, 0))
NO_GOAL_POTENTIAL.table.flags.writeable = False


@njit(cache=True, nogil=True)
def _pymax(a: float, b: float) -> float:
    # Python's max(a, b): the first argument unless the second is strictly greater
    return b if b > a else a  # noqa: FURB136 (max(a, b) in numba may pick the other zero)


@njit(cache=True, nogil=True)
def _pymin(a: float, b: float) -> float:
    return b if b < a else a  # noqa: FURB136


@njit(cache=True, nogil=True)
def _flat(x: float, y: float, grid: GridLookup) -> int:
    # Costmap.flat_index for one point (same arithmetic: +1 then -1 turns truncation into floor).
    ix = np.int64((x - grid.origin_x_m) * grid.inv_resolution_per_m + 1.0) - 1
    iy = np.int64((y - grid.origin_y_m) * grid.inv_resolution_per_m + 1.0) - 1
    if ix < 0 or ix >= grid.nx or iy < 0 or iy >= grid.ny:
        return grid.nx * grid.ny
    return iy * grid.nx + ix


@njit(cache=True, nogil=True)
def score_tick(x0: float, y0: float, th0: float, v_mps: float, omega_radps: float, gx: float,
               gy: float, scorer: DWAScorer, goal: GoalPotential) -> tuple[int, float, float]:
    """``(sample, v, omega)``: the chosen sample of the dynamic window around the executed
    ``(v_mps, omega_radps)`` at pose ``(x0, y0, th0)`` for the scoring target ``(gx, gy)``
    and its command, or ``(BLOCKED, 0, 0)`` (no admissible arc at all) or ``(NO_MOVE, 0, 0)``
    (the best admissible arc does not move).

    The clearance field bounds (``scorer.lip``, ``scorer.zero_cost_m``) let it skip lookups
    whose outcome is already known: a circle's clearance only matters through ``>=``
    comparisons with the two thresholds, and a cell's clearance bounds that of every cell
    within reach, so a footprint whose centre cell is clear enough passes without its other
    circles being looked up, and when the start cell is clear enough every arc passes (and,
    past ``zero_cost_m``, costs 0) without any lookup. Same result, fewer lookups in open
    space."""
    sc = scorer
    lin, ang, t, off = sc.linear_grid, sc.angular_grid, sc.rollout_t_s, sc.circle_offsets_m
    clear_tab, cost_tab, grid, lip = sc.clearance_table, sc.cost_table, sc.grid, sc.lip
    centre, n_ang, tol_m = sc.centre_circle, sc.angular_samples, sc.goal_tolerance_m
    use_pot, pot_tab, pot_grid = goal.active, goal.table, goal.grid
    # the dynamic window (Python's max/min tie rules, like the reference)
    dt_c = sc.control_dt_s
    v_lo = _pymax(-sc.max_reverse_speed_mps, v_mps - sc.max_accel_mps2 * dt_c)
    v_hi = _pymin(sc.max_speed_mps, v_mps + sc.max_accel_mps2 * dt_c)
    w_lo = _pymax(-sc.max_yaw_rate_radps, omega_radps - sc.max_yaw_accel_radps2 * dt_c)
    w_hi = _pymin(sc.max_yaw_rate_radps, omega_radps + sc.max_yaw_accel_radps2 * dt_c)
    v = np.empty(lin.shape[0])
    w = np.empty(lin.shape[0])
    inv, ox, oy, nx, ny = (grid.inv_resolution_per_m, grid.origin_x_m, grid.origin_y_m, grid.nx,
                           grid.ny)
    required_m, circle_m, zero_cost_m = sc.required_clearance_m, sc.circle_radius_m, sc.zero_cost_m
    path_bias, heading_bias = sc.path_distance_bias, sc.heading_bias
    obstacle_bias, stuck = sc.obstacle_cost_bias, sc.stuck_speed_mps
    n_s, n_k, n_c = v.shape[0], t.shape[0], off.shape[0]
    w_mid, w_half = (w_lo + w_hi) / 2.0, (w_hi - w_lo) / 2.0
    for s in range(n_s):
        v[s] = v_lo + (v_hi - v_lo) * lin[s]
        w[s] = w_mid + w_half * ang[s]
    s0, c0 = math.sin(th0), math.cos(th0)
    # The current pose's clearance (every arc starts there) fixes both thresholds up front, so
    # an arc is dropped as soon as it falls below the lower one (it can never be chosen).
    now32 = np.float32(np.inf)
    for c in range(n_c):
        cl = clear_tab[_flat(x0 + c0 * off[c], y0 + s0 * off[c], grid)]
        now32 = min(now32, cl)
    now_m = float(now32) - 1e-6
    thr0 = np.float32(min(required_m, now_m))
    thr1 = np.float32(min(circle_m, now_m))
    base_cost = cost_tab[_flat(x0 + c0 * off[centre], y0 + s0 * off[centre], grid)
                         if centre >= 0 else _flat(x0, y0, grid)]
    # Lookup skipping (docstring). A point's cell clearance minus lip * (distance + cell
    # diagonal) bounds the clearance of the cell of any point that far away; the bounds hold
    # only for points on the map, hence the inner box.
    cell_m = 1.0 / inv
    diag_m = math.sqrt(2.0) * cell_m
    max_off = 0.0
    for c in range(n_c):
        max_off = max(max_off, abs(off[c]))
    thr_hi = float(max(thr0, thr1)) + _SKIP_MARGIN_M
    point_skip = thr_hi + lip * (max_off + diag_m)
    lo_x, hi_x = ox + max_off + cell_m, ox + nx * cell_m - max_off - cell_m
    lo_y, hi_y = oy + max_off + cell_m, oy + ny * cell_m - max_off - cell_m
    reach_m = max(abs(v_lo), abs(v_hi)) * t[n_k - 1]
    start_clear = float(clear_tab[_flat(x0, y0, grid)])
    start_inside = (lo_x + reach_m <= x0 <= hi_x - reach_m) and (
        lo_y + reach_m <= y0 <= hi_y - reach_m)
    # the least clearance any cell an arc's circles touch can have
    reach_clear = start_clear - lip * (reach_m + max_off + diag_m)
    all_clear = start_inside and reach_clear >= thr_hi
    all_free = all_clear and reach_clear > zero_cost_m + _SKIP_MARGIN_M
    # sin/cos of the headings depend on omega only: a sample whose omega equals that of the
    # sample n_ang before it (the window repeats the omega samples for every v) reads the
    # headings of the first sample with that omega (its row ``root[s]`` of the tables)
    sin_tab = np.empty((n_s, n_k))
    cos_tab = np.empty((n_s, n_k))
    root = np.empty(n_s, dtype=np.int64)
    # the headings advance by omega * dt per step: rotate (sin, cos) by that angle
    dt = t[1] - t[0]
    for s in range(n_s):
        ws = w[s]
        src = s - n_ang if s >= n_ang and w[s - n_ang] == ws else s
        rs = root[src] if src != s else s
        root[s] = rs
        if rs == s:
            _rotations(sin_tab, cos_tab, s, s0, c0, math.sin(ws * dt), math.cos(ws * dt))
    clearance = np.empty(n_s, dtype=np.float32)
    # per admissible arc, over its points after the start: the least Euclidean goal distance
    # and the least goal-map distance (an unreachable cell counts 1e3 + Euclidean), and each at
    # the last point; the path term takes the goal-map ones when any arc point reaches the goal
    # map, else the Euclidean ones (the numpy reference's goal_dist, reduced on the fly)
    along_m = np.empty(n_s)
    gmin_pot = np.empty(n_s)
    last_pot = np.empty(n_s)
    last_eu = np.empty(n_s)
    end_x = np.empty(n_s)
    end_y = np.empty(n_s)
    obstacle = np.empty(n_s)
    any_pot = False
    for s in range(n_s):
        vs, ws = v[s], w[s]
        rs = root[s]
        straight = abs(ws) < 1e-6
        r = vs / (1.0 if straight else ws)
        # step 0 is the current pose: its circles' clearance is now32, its centre's cost
        # base_cost (the lookups made above)
        cmin = now32
        cmax = int(base_cost)
        tx = x0
        ty = y0
        along = np.inf
        g_pot = np.inf
        p = np.inf
        e = np.inf
        for k in range(1, n_k):
            tk = t[k]
            sin_th = sin_tab[rs, k]
            cos_th = cos_tab[rs, k]
            if straight:
                vt = vs * tk
                tx = x0 + vt * c0
                ty = y0 + vt * s0
            else:
                tx = x0 + r * (sin_th - s0)
                ty = y0 - r * (cos_th - c0)
            if not all_free:
                # the centre circle's cell (the arc point's when there is none) gives the cost
                if centre >= 0:
                    i0 = _flat(tx + cos_th * off[centre], ty + sin_th * off[centre],
                               grid)
                else:
                    i0 = _flat(tx, ty, grid)
                cmax = max(cmax, cost_tab[i0])
                if not all_clear:
                    cl0 = clear_tab[i0]
                    if cl0 >= point_skip and lo_x <= tx <= hi_x and lo_y <= ty <= hi_y:
                        if centre >= 0:
                            cmin = min(cmin, cl0)
                    else:
                        for c in range(n_c):
                            if c == centre:
                                cl = cl0
                            else:
                                cl = clear_tab[_flat(tx + cos_th * off[c], ty + sin_th * off[c],
                                                     grid)]
                            cmin = min(cmin, cl)
            if cmin < thr1:
                break
            dx, dy = gx - tx, gy - ty
            e = math.sqrt(dx * dx + dy * dy)
            along = min(along, e)
            if use_pot:
                p = pot_tab[_flat(tx, ty, pot_grid)]
                if math.isfinite(p):
                    any_pot = True
                    g_pot = min(g_pot, p)
                else:
                    p = 1e3 + e
                    g_pot = min(g_pot, p)
        clearance[s] = cmin
        if cmin < thr1:
            continue
        along_m[s] = along
        gmin_pot[s] = g_pot
        last_pot[s] = p
        last_eu[s] = e
        end_x[s] = tx
        end_y[s] = ty
        obstacle[s] = float(cmax - base_cost)
    if use_pot and not any_pot:
        # the numpy reference asks whether *any* arc point (dropped arcs included) reaches
        # the goal map: finish the dropped arcs' lookups
        for s in range(n_s):
            if clearance[s] >= thr1 or any_pot:
                continue
            ws = w[s]
            rs = root[s]
            straight = abs(ws) < 1e-6
            r = v[s] / (1.0 if straight else ws)
            for k in range(1, n_k):
                tk = t[k]
                if straight:
                    tx = x0 + (v[s] * tk) * c0
                    ty = y0 + (v[s] * tk) * s0
                else:
                    tx = x0 + r * (sin_tab[rs, k] - s0)
                    ty = y0 - r * (cos_tab[rs, k] - c0)
                if math.isfinite(pot_tab[_flat(tx, ty, pot_grid)]):
                    any_pot = True
                    break
    admissible = False
    for s in range(n_s):
        if clearance[s] >= thr1:
            admissible = True
            break
    if not admissible:
        return BLOCKED, 0.0, 0.0
    # score = (path term + heading_bias * heading error) + obstacle term. The heading error
    # (two atan2, a sin and a cos) is computed lazily: with it left out, a score is a lower
    # bound of the full one (float addition is monotone, heading_bias >= 0), and an arc
    # whose bound is already above the best full score cannot be chosen.
    score = np.empty(n_s)  # the full score where ``exact``, else the lower bound
    exact = np.ones(n_s, dtype=np.bool_)
    path_term = np.empty(n_s)
    obstacle_term = np.empty(n_s)
    for s in range(n_s):
        if clearance[s] < thr1:
            score[s] = np.inf
            continue
        along = along_m[s]
        if use_pot and any_pot:
            path_term[s] = path_bias * min(last_pot[s], gmin_pot[s] + tol_m)
        else:
            path_term[s] = path_bias * min(last_eu[s], along + tol_m)
        obstacle_term[s] = obstacle_bias * obstacle[s]
        # the heading error counts only away from the waypoint
        exact[s] = along <= tol_m
        score[s] = path_term[s] + heading_bias * 0.0 + obstacle_term[s]
        if not exact[s] and not heading_bias >= 0.0:
            score[s] = _full_score(s, path_term, obstacle_term, heading_bias, gx, gy, end_x,
                                   end_y, th0, w, t[n_k - 1])
            exact[s] = True
    for thr in (thr0, thr1):
        while True:
            # the first lowest value among the admissible arcs; a bound is made exact and the
            # scan repeated, until the lowest value is a full score (the full scores' argmin)
            best = -1
            best_score = np.inf
            for s in range(n_s):
                if clearance[s] >= thr and (best < 0 or score[s] < best_score):
                    best, best_score = s, score[s]
            if best < 0 or exact[best]:
                break
            score[best] = _full_score(best, path_term, obstacle_term, heading_bias, gx, gy,
                                      end_x, end_y, th0, w, t[n_k - 1])
            exact[best] = True
        if best >= 0 and math.isfinite(best_score) and (
                abs(v[best]) >= stuck or abs(w[best]) >= stuck):
            return best, v[best], w[best]
    return NO_MOVE, 0.0, 0.0


def clearance_bounds(clearance_m: np.ndarray, cost: np.ndarray, resolution_m: float
                     ) -> tuple[float, float]:
    """``(lip, zero_cost_m)`` of a costmap for :func:`score_tick`'s lookup skipping, measured
    on its own tables (no assumption about how they were made).

    ``lip``: the clearance of two cells whose centres are ``d`` apart differs by at most
    ``lip * d``: the largest change between 8-neighbours per metre of their distance, times
    the longest octile path per unit straight distance (inf when the grid holds a non-finite
    value: nothing is skipped). ``zero_cost_m``: every cell with a clearance above it has cost
    0 (-inf when no cell has a cost)."""
    c = np.asarray(clearance_m, dtype=np.float64)
    steps = [np.abs(np.diff(c, axis=0)) / resolution_m, np.abs(np.diff(c, axis=1)) / resolution_m,
             np.abs(c[1:, 1:] - c[:-1, :-1]) / (math.sqrt(2.0) * resolution_m),
             np.abs(c[1:, :-1] - c[:-1, 1:]) / (math.sqrt(2.0) * resolution_m)]
    if not np.isfinite(c).all():
        lip = math.inf
    else:
        lip = max((float(s.max()) for s in steps if s.size), default=0.0) * _OCTILE_PER_EUCLID
    costly = c[np.asarray(cost) > 0]
    zero_cost_m = float(costly.max()) if costly.size else -math.inf
    return lip, zero_cost_m


@njit(cache=True, nogil=True)
def _rotations(sin_tab: np.ndarray, cos_tab: np.ndarray, row: int, s0: float, c0: float,
               rot_s: float, rot_c: float) -> None:
    # the headings of one omega from (s0, c0), each step's from the step before's, as
    # DWAPlanner's numpy reference computes them
    sin_tab[row, 0] = s0
    cos_tab[row, 0] = c0
    for k in range(1, sin_tab.shape[1]):
        sp, cp = sin_tab[row, k - 1], cos_tab[row, k - 1]
        sin_tab[row, k] = sp * rot_c + cp * rot_s
        cos_tab[row, k] = cp * rot_c - sp * rot_s


@njit(cache=True, nogil=True)
def _full_score(s: int, path_term: np.ndarray, obstacle_term: np.ndarray, heading_bias: float,
                gx: float, gy: float, end_x: np.ndarray, end_y: np.ndarray, th0: float,
                w: np.ndarray, horizon_s: float) -> float:
    """Arc ``s``'s score with its heading error (what the numpy reference computes)."""
    bearing = math.atan2(gy - end_y[s], gx - end_x[s]) - (th0 + w[s] * horizon_s)
    h = abs(math.atan2(math.sin(bearing), math.cos(bearing)))
    return path_term[s] + heading_bias * h + obstacle_term[s]
