"""Pre/post-processing of the PilotNet baseline.

Input: ``cat(standardised lidar stack, semantic stack)`` along channels -> ``(B, 2m, 72)``, rolled
so that beam 0 (dead ahead) sits at index 36. The lidar uses one scalar mean/std. Target:
(v, omega) in the normalised [-1, 1] box of the robot limits; output clipped to it.
"""

from __future__ import annotations

import torch

from bcnav_pipeline.constants import ACTION, OBS_LIDAR_STACK, OBS_SEMANTIC_STACK
from bcnav_pipeline.policies.bojarski.configuration_bojarski import BojarskiConfig
from bcnav_pipeline.policies.control_actions import (
    action_box,
    control_metrics,
    from_unit_box,
    to_unit_box,
)
from bcnav_pipeline.policies.processor_base import (
    Columns,
    Processor,
    Stats,
    mean_std,
    require,
)


class BojarskiProcessor(Processor):
    config: BojarskiConfig
    #: stacks of consecutive control frames (row 0 current, 1 previous, zeros before the start)
    input_keys = (OBS_LIDAR_STACK, OBS_SEMANTIC_STACK)

    def __init__(self, config: BojarskiConfig, stats: Stats) -> None:
        super().__init__(config, stats)
        self._centre, self._half = action_box(
            config.max_speed_mps, config.max_reverse_speed_mps, config.max_yaw_rate_radps
        )

    @classmethod
    def compute_stats(cls, config: BojarskiConfig, columns: Columns) -> Stats:
        shape = (config.stack_size, config.num_segments)
        return {OBS_LIDAR_STACK: mean_std(require(columns, OBS_LIDAR_STACK, shape))}

    def inputs(self, columns: Columns) -> tuple[torch.Tensor, ...]:
        shape = (self.config.stack_size, self.config.num_segments)
        lidar = self.standardise(require(columns, OBS_LIDAR_STACK, shape), OBS_LIDAR_STACK)
        semantic = require(columns, OBS_SEMANTIC_STACK, shape).to(torch.float32)
        perception = torch.cat((lidar, semantic), dim=1)
        return (torch.roll(perception, shifts=self.config.num_segments // 2, dims=2),)

    def targets(self, columns: Columns) -> torch.Tensor:
        return to_unit_box(require(columns, ACTION, (2,)), self._centre, self._half)

    def postprocess(self, output: torch.Tensor) -> torch.Tensor:
        """Output -> (v [m/s], omega [rad/s]), clipped to the robot's limits."""
        return from_unit_box(output.clamp(-1.0, 1.0), self._centre, self._half)

    def metrics(self, output: torch.Tensor, target: torch.Tensor) -> dict[str, torch.Tensor]:
        return control_metrics(self.postprocess(output), self.postprocess(target))
