"""The kinematic motion model's constants as data, for compiled rollout loops."""

from __future__ import annotations

from dataclasses import dataclass

from bcnav_pipeline.worlds.geometry import CheckerArrays


@dataclass(frozen=True)
class KinematicModel:
    """What a compiled loop needs to reproduce :meth:`Simulation.step` (kinematic model): the
    control period, the command limits it clips to and the footprint collision test."""

    dt_s: float
    max_reverse_speed_mps: float
    max_speed_mps: float
    max_yaw_rate_radps: float
    checker: CheckerArrays
