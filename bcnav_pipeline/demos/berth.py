"""The wide berth of the scripted human stand-in (:mod:`bcnav_pipeline.demos.scripted`): when a
target-labelled obstacle comes into view, and how the operator's route bends around it.

Pure geometry on the world's obstacle footprints (no simulator, no costmap, no learner):

* :class:`Lookout`: a target counts as *in view* once part of its outline lies within the
  semantic cameras' range and the straight line to it crosses no other obstacle (the four corner
  cameras see all around). Targets close together
  (:func:`bcnav_pipeline.worlds.geometry.obstacle_groups`) are seen as one group,
  the way a person takes in a pile of crates; seen groups are remembered.
* :func:`bend_route`: the route is shifted sideways, away from the target, on the side the
  route already passes it, until every route point keeps ``berth_m`` from the target's
  footprint. The shift eases in and out along the route (at most ``slope`` metres of sideways
  shift per metre of route, from nothing at the route's start and end), and it is capped
  wherever it would take the route inside the clearance kept from other obstacles (the ordinary
  clearance from unlabelled ones, the berth from other targets).
* :func:`keep_clear`: the route moved out to the ordinary clearance from unlabelled obstacles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from bcnav_pipeline.evaluation.metrics import resample_by_arc_length
from bcnav_pipeline.worlds.geometry import (
    closest_points_on_obstacle_m,
    distance_to_obstacle_m,
    distance_to_obstacles_m,
)
from bcnav_pipeline.worlds.model import Obstacle, World

#: Spacing of the operator's route points [m].
ROUTE_SPACING_M = 0.1
#: Spacing of the outline points a target is looked at, and of the sight-line samples [m].
SIGHT_STEP_M = 0.25
_BISECTION_STEPS = 24


def resample_route(route_xy_m: np.ndarray, spacing_m: float = ROUTE_SPACING_M) -> np.ndarray:
    """The route as points ``spacing_m`` apart along its length (first and last kept)."""
    route = np.asarray(route_xy_m, dtype=np.float64).reshape(-1, 2)
    length_m = float(np.hypot(*np.diff(route, axis=0).T).sum()) if len(route) > 1 else 0.0
    return resample_by_arc_length(route, max(2, math.ceil(length_m / spacing_m) + 1))


def _outline_points(obstacle: Obstacle, step_m: float) -> np.ndarray:
    hx, hy = obstacle.half_extents_xy_m()
    if obstacle.shape == "cylinder":
        n = max(8, math.ceil(2 * math.pi * hx / step_m))
        a = np.linspace(0.0, 2 * math.pi, n, endpoint=False)
        return np.asarray(obstacle.center_xy_m) + hx * np.stack([np.cos(a), np.sin(a)], axis=1)
    c, s = math.cos(obstacle.yaw_rad), math.sin(obstacle.yaw_rad)
    corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])
    corners = corners @ np.array([[c, s], [-s, c]]) + np.asarray(obstacle.center_xy_m)
    edges = []
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        n = max(1, math.ceil(float(np.linalg.norm(b - a)) / step_m))
        edges.append(a + np.linspace(0.0, 1.0, n, endpoint=False)[:, None] * (b - a))
    return np.concatenate(edges)


class Lookout:
    """Which groups of target-labelled obstacles an operator at a given position has seen
    (module docstring): a group counts as seen once any member is; :meth:`look` returns the
    groups seen for the first time."""

    def __init__(self, world: World, groups: Sequence[tuple[Obstacle, ...]], range_m: float) -> None:
        self.range_m = range_m
        self._groups = list(groups)
        self._views = [[(_outline_points(t, SIGHT_STEP_M),
                         tuple(o for o in world.obstacles if o is not t)) for t in group]
                       for group in self._groups]
        self.seen: list[tuple[Obstacle, ...]] = []

    def look(self, xy_m: Sequence[float]) -> list[tuple[Obstacle, ...]]:
        here = np.asarray(xy_m, dtype=np.float64)
        new = []
        for group, views in zip(self._groups, self._views):
            if group in self.seen:
                continue
            for outline, blockers in views:
                near = outline[np.hypot(*(outline - here).T) <= self.range_m]
                if len(near) and _any_clear_line(here, near, blockers):
                    self.seen.append(group)
                    new.append(group)
                    break
        return new


def _any_clear_line(origin: np.ndarray, ends: np.ndarray, blockers: tuple[Obstacle, ...]) -> bool:
    """Whether any straight line from ``origin`` to one of ``ends`` misses every blocker (the
    last sample, on the target's own outline, is left out)."""
    longest = float(np.hypot(*(ends - origin).T).max())
    n = max(2, math.ceil(longest / SIGHT_STEP_M))
    t = np.linspace(0.0, 1.0, n, endpoint=False)[1:]
    samples = origin + t[None, :, None] * (ends - origin)[:, None, :]
    clear = distance_to_obstacles_m(samples.reshape(-1, 2), blockers).reshape(len(ends), -1) > 0
    return bool(clear.all(axis=1).any())


def _unit_normals_left(route: np.ndarray) -> np.ndarray:
    tangent = np.gradient(route, axis=0)
    norm = np.maximum(np.hypot(*tangent.T), 1e-12)
    tangent = tangent / norm[:, None]
    return np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)


def _nearest(points: np.ndarray, obstacles: Sequence[Obstacle]) -> tuple[np.ndarray, np.ndarray]:
    """Distance (N,) from each point to the nearest of ``obstacles`` and that nearest
    footprint point (N, 2)."""
    dist = np.full(len(points), np.inf)
    nearest = np.array(points, dtype=np.float64)
    for obstacle in obstacles:
        d = distance_to_obstacle_m(points, obstacle)
        closer = d < dist
        if closer.any():
            dist[closer] = d[closer]
            nearest[closer] = closest_points_on_obstacle_m(points[closer], obstacle)
    return dist, nearest


def keep_clear(route_xy_m: np.ndarray, obstacles: Sequence[Obstacle], clearance_m: float
               ) -> np.ndarray:
    """The route with every point nearer than ``clearance_m`` to an obstacle moved straight
    away from it to ``clearance_m``, where that brings it no nearer any other obstacle."""
    route = resample_route(route_xy_m)
    if not obstacles:
        return route
    for _ in range(3):
        dist, nearest = _nearest(route, obstacles)
        close = (dist < clearance_m) & (dist > 1e-9)
        if not close.any():
            break
        moved = route.copy()
        moved[close] = nearest[close] + (route[close] - nearest[close]) * (
            clearance_m / dist[close])[:, None]
        better = distance_to_obstacles_m(moved, tuple(obstacles)) >= np.minimum(dist, clearance_m)
        route = np.where((close & better)[:, None], moved, route)
    return resample_route(route)


def pass_side(route: np.ndarray, targets: Sequence[Obstacle]) -> int:
    """+1 when the route passes ``targets`` with them on its left, -1 on its right (at the
    route point nearest them)."""
    dist, nearest = _nearest(route, targets)
    i = int(np.argmin(dist))
    return 1 if float((nearest[i] - route[i]) @ _unit_normals_left(route)[i]) >= 0.0 else -1


def _shift_needed(points: np.ndarray, away: np.ndarray, targets: tuple[Obstacle, ...],
                  berth_m: float) -> np.ndarray:
    """Smallest sideways shift along ``away`` taking each point ``berth_m`` from the targets."""
    need = distance_to_obstacles_m(points, targets) < berth_m
    reach_m = max(math.hypot(*t.half_extents_xy_m()) for t in targets)
    lo = np.zeros(len(points))
    hi = np.where(need, berth_m + 2.0 * reach_m * len(targets), 0.0)
    for _ in range(_BISECTION_STEPS):
        mid = (lo + hi) / 2.0
        ok = distance_to_obstacles_m(points + mid[:, None] * away, targets) >= berth_m
        hi = np.where(need & ok, mid, hi)
        lo = np.where(need & ~ok, mid, lo)
    return hi


def _eased(shift_m: np.ndarray, arc_m: np.ndarray, slope: float) -> np.ndarray:
    """``max_k(shift_k - slope * |arc_j - arc_k|)``: the shift eases in and out along the route."""
    active = np.flatnonzero(shift_m > 0.0)
    if len(active) == 0:
        return shift_m
    ramps = shift_m[active][None, :] - slope * np.abs(arc_m[:, None] - arc_m[active][None, :])
    return np.maximum(ramps.max(axis=1), 0.0)


Keep = Sequence[tuple[tuple[Obstacle, ...], float]]
"""Groups of obstacles, each with the clearance the bend must not take the route inside [m]."""


def _keeps_clear(points: np.ndarray, keep: Keep, floors: list[np.ndarray]) -> np.ndarray:
    ok = np.ones(len(points), dtype=bool)
    for (obstacles, _), floor_m in zip(keep, floors):
        if obstacles:
            ok &= distance_to_obstacles_m(points, obstacles) >= floor_m
    return ok


def bend_route(
    route_xy_m: np.ndarray,
    targets: Sequence[Obstacle],
    berth_m: float,
    keep: Keep,
    slope: float,
) -> np.ndarray:
    """The route (module docstring) bent around ``targets`` (noticed together, passed on one
    side), resampled every :data:`ROUTE_SPACING_M`; unchanged where it keeps ``berth_m``. The
    bend never takes a route point nearer the obstacles of a ``keep`` group than that group's
    clearance (or than the point was, if nearer)."""
    route = resample_route(route_xy_m)
    targets = tuple(targets)
    if not targets or len(route) < 3 or distance_to_obstacles_m(route, targets).min() >= berth_m:
        return route
    away = -pass_side(route, targets) * _unit_normals_left(route)
    arc_m = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(route, axis=0).T))])
    # eased, and tapered to nothing at both ends: the route still starts where the operator is
    # and ends at the goal
    taper_m = slope * np.minimum(arc_m, arc_m[-1] - arc_m)
    shift = np.minimum(_eased(_shift_needed(route, away, targets, berth_m), arc_m, slope), taper_m)
    floors = [np.minimum(distance_to_obstacles_m(route, group), clearance_m) if group
              else np.zeros(len(route)) for group, clearance_m in keep]
    fits = _keeps_clear(route + shift[:, None] * away, keep, floors)
    lo, hi = np.zeros(len(route)), np.ones(len(route))
    for _ in range(_BISECTION_STEPS if not fits.all() else 0):
        mid = (lo + hi) / 2.0
        ok = _keeps_clear(route + (mid * shift)[:, None] * away, keep, floors)
        lo = np.where(~fits & ok, mid, lo)
        hi = np.where(~fits & ~ok, mid, hi)
    scale = np.where(fits, 1.0, lo)
    return resample_route(route + (scale * shift)[:, None] * away)


def nearer_than_allowed(point_xy_m: np.ndarray, reference_xy_m: np.ndarray, keep: Keep) -> bool:
    """Whether ``point_xy_m`` is nearer the obstacles of some ``keep`` group than that group's
    clearance allows (or than ``reference_xy_m`` is, if that is nearer)."""
    point, reference = np.atleast_2d(point_xy_m), np.atleast_2d(reference_xy_m)
    for obstacles, clearance_m in keep:
        if obstacles:
            floor_m = min(float(distance_to_obstacles_m(reference, obstacles)[0]), clearance_m)
            if float(distance_to_obstacles_m(point, obstacles)[0]) < floor_m:
                return True
    return False
