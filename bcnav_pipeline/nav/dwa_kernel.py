"""Optional numba fast path of :meth:`DWAPlanner.command` (one control tick's scoring).

:func:`score_tick` rolls out every sampled ``(v, omega)`` arc, looks up footprint clearance,
goal distance and cost, and returns the selected sample, in one compiled loop without
temporary arrays. It mirrors the numpy reference in :mod:`bcnav_pipeline.nav.local_planner`
operation by operation (same formulas, same float32 comparisons, first minimum on ties), so
both give identical commands; ``tests/test_nav_dwa_kernel.py`` checks that. ``AVAILABLE`` is
False when numba is not installed; the planner then uses the numpy reference.
"""

from __future__ import annotations

import math

import numpy as np

from bcnav_pipeline.numba_compat import AVAILABLE, njit  # noqa: F401 (AVAILABLE: re-exported)

BLOCKED = -1
NO_MOVE = -2


@njit(cache=True, nogil=True)
def _flat(x: float, y: float, inv: float, ox: float, oy: float, nx: int, ny: int) -> int:
    # Costmap.flat_index for one point (same arithmetic: +1 then -1 turns truncation into floor).
    ix = np.int64((x - ox) * inv + 1.0) - 1
    iy = np.int64((y - oy) * inv + 1.0) - 1
    if ix < 0 or ix >= nx or iy < 0 or iy >= ny:
        return nx * ny
    return iy * nx + ix


@njit(cache=True, nogil=True)
def score_tick(
    x0: float, y0: float, th0: float, lin: np.ndarray, ang: np.ndarray,
    v_lo: float, v_hi: float, w_lo: float, w_hi: float, v: np.ndarray, w: np.ndarray,
    t: np.ndarray,
    off: np.ndarray, clear_tab: np.ndarray, cost_tab: np.ndarray,
    inv: float, ox: float, oy: float, nx: int, ny: int,
    gx: float, gy: float, use_pot: bool, pot_tab: np.ndarray,
    pinv: float, pox: float, poy: float, pnx: int, pny: int,
    required_m: float, circle_m: float, tol_m: float,
    path_bias: float, heading_bias: float, obstacle_bias: float, centre: int,
    stuck: float, n_ang: int,
) -> int:
    """Index of the chosen sample, ``BLOCKED`` (no admissible arc at all) or ``NO_MOVE``
    (the best admissible arc does not move). Fills ``v``, ``w`` with the window's samples
    (``DWAPlanner._window`` from its bounds and the unit grids ``lin``, ``ang``)."""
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
        cl = clear_tab[_flat(x0 + c0 * off[c], y0 + s0 * off[c], inv, ox, oy, nx, ny)]
        now32 = min(now32, cl)
    now_m = float(now32) - 1e-6
    thr0 = np.float32(min(required_m, now_m))
    thr1 = np.float32(min(circle_m, now_m))
    base_cost = cost_tab[_flat(x0 + c0 * off[centre], y0 + s0 * off[centre], inv, ox, oy, nx, ny)
                         if centre >= 0 else _flat(x0, y0, inv, ox, oy, nx, ny)]
    # sin/cos of the headings depend on omega only: a sample whose omega equals that of the
    # sample n_ang before it (the window repeats the omega samples for every v) reads the
    # headings of the first sample with that omega (its row ``root[s]`` of the tables)
    sin_tab = np.empty((n_s, n_k))
    cos_tab = np.empty((n_s, n_k))
    filled = np.zeros(n_s, dtype=np.int64)  # how many steps of a root row are computed
    root = np.empty(n_s, dtype=np.int64)
    clearance = np.empty(n_s, dtype=np.float32)
    gd = np.empty((n_s, n_k - 1))
    eu = np.empty((n_s, n_k - 1))
    end_x = np.empty(n_s)
    end_y = np.empty(n_s)
    obstacle = np.empty(n_s)
    any_pot = False
    for s in range(n_s):
        vs, ws = v[s], w[s]
        src = s - n_ang if s >= n_ang and w[s - n_ang] == ws else s
        rs = root[src] if src != s else s
        root[s] = rs
        straight = abs(ws) < 1e-6
        r = vs / (1.0 if straight else ws)
        cmin = np.float32(np.inf)
        cmax = 0
        tx = x0
        ty = y0
        for k in range(n_k):
            tk = t[k]
            if k >= filled[rs]:
                th = th0 + ws * tk
                sin_tab[rs, k] = math.sin(th)
                cos_tab[rs, k] = math.cos(th)
                filled[rs] = k + 1
            sin_th = sin_tab[rs, k]
            cos_th = cos_tab[rs, k]
            if straight:
                vt = vs * tk
                tx = x0 + vt * c0
                ty = y0 + vt * s0
            else:
                tx = x0 + r * (sin_th - s0)
                ty = y0 - r * (cos_th - c0)
            for c in range(n_c):
                i = _flat(tx + cos_th * off[c], ty + sin_th * off[c], inv, ox, oy, nx, ny)
                cl = clear_tab[i]
                cmin = min(cmin, cl)
                if c == centre:
                    cc = cost_tab[i]
                    cmax = max(cmax, cc)
            if cmin < thr1:
                break
            if centre < 0:
                cc = cost_tab[_flat(tx, ty, inv, ox, oy, nx, ny)]
                cmax = max(cmax, cc)
            if k > 0:
                dx, dy = gx - tx, gy - ty
                e = math.sqrt(dx * dx + dy * dy)
                eu[s, k - 1] = e
                if use_pot:
                    p = pot_tab[_flat(tx, ty, pinv, pox, poy, pnx, pny)]
                    gd[s, k - 1] = p
                    if math.isfinite(p):
                        any_pot = True
                else:
                    gd[s, k - 1] = e
        clearance[s] = cmin
        if cmin < thr1:
            continue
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
                    if k >= filled[rs]:
                        th = th0 + ws * tk
                        sin_tab[rs, k] = math.sin(th)
                        cos_tab[rs, k] = math.cos(th)
                        filled[rs] = k + 1
                    tx = x0 + r * (sin_tab[rs, k] - s0)
                    ty = y0 - r * (cos_tab[rs, k] - c0)
                if math.isfinite(pot_tab[_flat(tx, ty, pinv, pox, poy, pnx, pny)]):
                    any_pot = True
                    break
    admissible = False
    for s in range(n_s):
        if clearance[s] >= thr1:
            admissible = True
            break
    if not admissible:
        return BLOCKED
    score = np.empty(n_s)
    for s in range(n_s):
        if clearance[s] < thr1:
            score[s] = np.inf
            continue
        along = np.inf
        gmin = np.inf
        for k in range(n_k - 1):
            e = eu[s, k]
            along = min(along, e)
            if use_pot and any_pot:
                p = gd[s, k]
                g = p if math.isfinite(p) else 1e3 + e
            else:
                g = e
            gd[s, k] = g
            gmin = min(gmin, g)
        h = 0.0
        if along > tol_m:  # the heading error counts only away from the waypoint
            bearing = math.atan2(gy - end_y[s], gx - end_x[s]) - (th0 + w[s] * t[n_k - 1])
            h = abs(math.atan2(math.sin(bearing), math.cos(bearing)))
        score[s] = (path_bias * min(gd[s, n_k - 2], gmin + tol_m) + heading_bias * h
                    + obstacle_bias * obstacle[s])
    for thr in (thr0, thr1):
        best = -1
        best_score = np.inf
        for s in range(n_s):
            if clearance[s] >= thr and (best < 0 or score[s] < best_score):
                best, best_score = s, score[s]
        if best >= 0 and math.isfinite(best_score) and (
                abs(v[best]) >= stuck or abs(w[best]) >= stuck):
            return best
    return NO_MOVE
