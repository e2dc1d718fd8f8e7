"""The kinematic motion model in plain Python: the reference of
:func:`bcnav_pipeline.sim.kinematic.kinematic_step` and of the footprint collision test it runs
(:func:`bcnav_pipeline.worlds.geometry.footprint_first_hit`)."""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass

from bcnav_pipeline.worlds.model import Obstacle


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


class ReferenceFootprintChecker:
    """Exact oriented-rectangle test of a ``length_m x width_m`` footprint (grown by
    ``padding_m``) against every obstacle footprint, with a uniform grid (``cell_m``) listing
    per cell the obstacles whose bounding box grown by the footprint's circumscribed radius
    touches it. Touching counts as a collision."""

    def __init__(self, obstacles: tuple[Obstacle, ...], length_m: float, width_m: float,
                 padding_m: float = 0.0, cell_m: float = 2.0) -> None:
        self.half_length_m = length_m / 2.0 + padding_m
        self.half_width_m = width_m / 2.0 + padding_m
        self.cell_m = cell_m
        reach_m = math.hypot(self.half_length_m, self.half_width_m)
        self.shapes: list[_Box | _Circle] = []
        self.grid: dict[tuple[int, int], list[int]] = defaultdict(list)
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
            self.shapes.append(shape)
            for i in range(math.floor((cx - ex - reach_m) / cell_m),
                           math.floor((cx + ex + reach_m) / cell_m) + 1):
                for j in range(math.floor((cy - ey - reach_m) / cell_m),
                               math.floor((cy + ey + reach_m) / cell_m) + 1):
                    self.grid[(i, j)].append(index)

    def first_hit(self, x_m: float, y_m: float, yaw_rad: float) -> int:
        """Index of an obstacle hit at this pose (the first of its grid cell), or -1."""
        candidates = self.grid.get((math.floor(x_m / self.cell_m), math.floor(y_m / self.cell_m)),
                                   [])
        a, b = self.half_length_m, self.half_width_m
        c1, s1 = math.cos(yaw_rad), math.sin(yaw_rad)
        for index in candidates:
            shape = self.shapes[index]
            dx, dy = shape.cx - x_m, shape.cy - y_m
            if isinstance(shape, _Circle):
                # the circle's centre in the footprint's frame, and its nearest footprint point
                lx = dx * c1 + dy * s1
                ly = -dx * s1 + dy * c1
                qx = a if lx > a else max(lx, -a)
                qy = b if ly > b else max(ly, -b)
                if (lx - qx) ** 2 + (ly - qy) ** 2 <= shape.r * shape.r:
                    return index
                continue
            # separating axes: the four edge normals of the two rectangles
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


def reference_step(pose: tuple[float, float, float], v_mps: float, omega_radps: float,
                   dt_s: float, max_reverse_speed_mps: float, max_speed_mps: float,
                   max_yaw_rate_radps: float, checker: ReferenceFootprintChecker
                   ) -> tuple[tuple[float, float, float], bool]:
    """``(pose, collided)`` after one control period: ``(v, omega)`` clipped to the limits,
    the exact unicycle arc (yaw wrapped after a turn); a colliding step keeps the old pose."""
    v = min(max(float(v_mps), -max_reverse_speed_mps), max_speed_mps)
    w = min(max(float(omega_radps), -max_yaw_rate_radps), max_yaw_rate_radps)
    x, y, yaw = pose
    if abs(w) < 1e-9:
        nx, ny, nyaw = x + v * dt_s * math.cos(yaw), y + v * dt_s * math.sin(yaw), yaw
    else:
        nyaw = yaw + w * dt_s
        r = v / w
        nx = x + r * (math.sin(nyaw) - math.sin(yaw))
        ny = y - r * (math.cos(nyaw) - math.cos(yaw))
        nyaw = math.atan2(math.sin(nyaw), math.cos(nyaw))
    if checker.first_hit(nx, ny, nyaw) >= 0:
        return pose, True
    return (nx, ny, nyaw), False
