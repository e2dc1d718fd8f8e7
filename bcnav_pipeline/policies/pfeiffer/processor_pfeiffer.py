"""Pre/post-processing of the Pfeiffer baseline.

Input row: ``[sector minima (36), goal distance, goal angle]`` where the minima [m] are
standardised with one scalar mean/std, the distance [m] with its own, and the goal angle [rad] is
divided by pi (so it lies in [-1, 1]). Target: (v, omega) mapped to [-1, 1] by the robot limits.
"""

from __future__ import annotations

import math

import torch

from bcnav_pipeline.constants import ACTION, OBS_GOAL, OBS_LIDAR
from bcnav_pipeline.policies.control_actions import (
    action_box,
    control_metrics,
    from_unit_box,
    to_unit_box,
)
from bcnav_pipeline.policies.pfeiffer.configuration_pfeiffer import PfeifferConfig
from bcnav_pipeline.policies.processor_base import (
    Columns,
    Processor,
    Stats,
    mean_std,
    require,
)

SECTOR_MINIMA = "sector_minima_m"
GOAL_DISTANCE = "goal_distance_m"


def sector_minima(lidar_m: torch.Tensor, num_sectors: int) -> torch.Tensor:
    """``(B, n)`` ranges -> ``(B, num_sectors)`` minimum of each run of n/num_sectors beams."""
    batch, beams = lidar_m.shape
    return lidar_m.reshape(batch, num_sectors, beams // num_sectors).amin(dim=2)


class PfeifferProcessor(Processor):
    config: PfeifferConfig
    input_keys = (OBS_LIDAR, OBS_GOAL)

    def __init__(self, config: PfeifferConfig, stats: Stats) -> None:
        super().__init__(config, stats)
        self._centre, self._half = action_box(
            config.max_speed_mps, config.max_reverse_speed_mps, config.max_yaw_rate_radps
        )

    @classmethod
    def compute_stats(cls, config: PfeifferConfig, columns: Columns) -> Stats:
        lidar = require(columns, OBS_LIDAR, (config.num_beams,)).to(torch.float32)
        goal = require(columns, OBS_GOAL, (2,))
        return {
            SECTOR_MINIMA: mean_std(sector_minima(lidar, config.num_sectors)),
            GOAL_DISTANCE: mean_std(goal[:, 1]),
        }

    def inputs(self, columns: Columns) -> tuple[torch.Tensor, ...]:
        c = self.config
        lidar = require(columns, OBS_LIDAR, (c.num_beams,)).to(torch.float32)
        goal = require(columns, OBS_GOAL, (2,)).to(torch.float32)
        minima = self.standardise(sector_minima(lidar, c.num_sectors), SECTOR_MINIMA)
        distance = self.standardise(goal[:, 1:2], GOAL_DISTANCE)
        angle = goal[:, 0:1] / math.pi
        return (torch.cat((minima, distance, angle), dim=1),)

    def targets(self, columns: Columns) -> torch.Tensor:
        return to_unit_box(require(columns, ACTION, (2,)), self._centre, self._half)

    def postprocess(self, output: torch.Tensor) -> torch.Tensor:
        """Normalised output -> (v [m/s], omega [rad/s]) within the robot's limits."""
        return from_unit_box(output, self._centre, self._half)

    def metrics(self, output: torch.Tensor, target: torch.Tensor) -> dict[str, torch.Tensor]:
        return control_metrics(self.postprocess(output), self.postprocess(target))
