"""The kinematic motion model: one control period of exact unicycle motion with a footprint
collision test, compiled, for :meth:`Simulation.step` and the compiled drive loop
(:mod:`bcnav_pipeline.nav.drive`) alike. Numba only (no pybullet)."""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from bcnav_pipeline.numba_cache import njit_cached
from bcnav_pipeline.worlds import geometry
from bcnav_pipeline.worlds.geometry import CheckerArrays, footprint_first_hit


class KinematicModel(NamedTuple):
    """The kinematic model's constants: the control period, the command limits it clips to
    and the footprint collision test (:attr:`FootprintCollisionChecker.arrays`)."""

    dt_s: float
    max_reverse_speed_mps: float
    max_speed_mps: float
    max_yaw_rate_radps: float
    checker: CheckerArrays


@njit(cache=True, nogil=True)
def _pymax(a: float, b: float) -> float:
    # Python's max(a, b): the first argument unless the second is strictly greater
    return b if b > a else a  # noqa: FURB136 (max(a, b) in numba may pick the other zero)


@njit(cache=True, nogil=True)
def _pymin(a: float, b: float) -> float:
    return b if b < a else a  # noqa: FURB136


@njit_cached(geometry)
def kinematic_step(x_m: float, y_m: float, yaw_rad: float, v_mps: float, omega_radps: float,
                   model: KinematicModel) -> tuple[float, float, float, bool]:
    """``(x, y, yaw, collided)`` after one control period with command ``(v, omega)``,
    clipped to the model's limits: the exact unicycle arc (yaw wrapped to (-pi, pi] after a
    turn), or the old pose and ``collided=True`` when the footprint at the new pose touches an
    obstacle."""
    v = _pymin(_pymax(v_mps, -model.max_reverse_speed_mps), model.max_speed_mps)
    w = _pymin(_pymax(omega_radps, -model.max_yaw_rate_radps), model.max_yaw_rate_radps)
    dt = model.dt_s
    if abs(w) < 1e-9:
        nx, ny, nyaw = x_m + v * dt * math.cos(yaw_rad), y_m + v * dt * math.sin(yaw_rad), yaw_rad
    else:
        nyaw = yaw_rad + w * dt
        r = v / w
        nx = x_m + r * (math.sin(nyaw) - math.sin(yaw_rad))
        ny = y_m - r * (math.cos(nyaw) - math.cos(yaw_rad))
        nyaw = math.atan2(math.sin(nyaw), math.cos(nyaw))
    if footprint_first_hit(nx, ny, nyaw, model.checker) >= 0:
        return x_m, y_m, yaw_rad, True
    return nx, ny, nyaw, False


@njit_cached(geometry)
def kinematic_step_of_fields(x_m: float, y_m: float, yaw_rad: float, v_mps: float,
                             omega_radps: float, dt_s: float, max_reverse_speed_mps: float,
                             max_speed_mps: float, max_yaw_rate_radps: float,
                             footprint: np.ndarray, grid_origin: np.ndarray,
                             cell_start: np.ndarray, cell_items: np.ndarray, shapes: np.ndarray
                             ) -> tuple[float, float, float, bool]:
    """:func:`kinematic_step` with the model's fields (:func:`model_fields`) as arguments, for a
    caller from Python every control tick (:meth:`Simulation.step`): numba types a NamedTuple
    argument field by field on every call, several times the cost of these plain arguments."""
    checker = CheckerArrays(footprint, grid_origin, cell_start, cell_items, shapes)
    return kinematic_step(x_m, y_m, yaw_rad, v_mps, omega_radps,
                          KinematicModel(dt_s, max_reverse_speed_mps, max_speed_mps,
                                         max_yaw_rate_radps, checker))


def model_fields(model: KinematicModel) -> tuple:
    """The arguments of :func:`kinematic_step_of_fields` after the pose and command."""
    return (model.dt_s, model.max_reverse_speed_mps, model.max_speed_mps,
            model.max_yaw_rate_radps, *model.checker)
