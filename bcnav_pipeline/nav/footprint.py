"""The robot footprint as seen by the costmap and the local planner.

The Husky is a rectangle (``length_m`` x ``width_m``). For the costmap (Nav2 semantics) only two
radii matter: the *inscribed* radius (half the width, the largest circle inside the footprint)
and the *circumscribed* radius (half the diagonal). For exact-enough collision checks the local
planner covers the rectangle with ``n`` equal circles centred on the robot's x axis (see
:func:`Footprint.circle_offsets_m`): every point of the rectangle lies inside one of them, so a
pose whose circle centres all have clearance >= ``circle_radius_m`` is collision-free.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bcnav_pipeline.config import RobotParams


@dataclass(frozen=True)
class Footprint:
    """Rectangular footprint centred on the robot's origin, x forward [m]."""

    length_m: float
    width_m: float
    num_circles: int = 3

    @classmethod
    def from_robot(cls, robot: RobotParams, num_circles: int = 3) -> Footprint:
        return cls(length_m=robot.length_m, width_m=robot.width_m, num_circles=num_circles)

    @property
    def inscribed_radius_m(self) -> float:
        return min(self.length_m, self.width_m) / 2.0

    @property
    def circumscribed_radius_m(self) -> float:
        return math.hypot(self.length_m, self.width_m) / 2.0

    def circle_offsets_m(self) -> np.ndarray:
        """x offsets (robot frame) of the covering circles, shape (n,) [m].

        The rectangle's length is split into ``n`` equal pieces; circle k sits at the centre of
        piece k, so it covers that piece (a ``length/n`` x ``width`` rectangle) entirely.
        """
        piece_m = self.length_m / self.num_circles
        return -self.length_m / 2.0 + piece_m * (np.arange(self.num_circles) + 0.5)

    @property
    def circle_radius_m(self) -> float:
        """Radius of each covering circle: half the diagonal of a ``length/n`` x ``width`` piece."""
        return math.hypot(self.length_m / self.num_circles, self.width_m) / 2.0
