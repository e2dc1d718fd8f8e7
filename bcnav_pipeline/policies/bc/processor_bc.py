"""Pre/post-processing of the BC model.

* lidar stack: standardised with one scalar mean/std over all beams and stack slots (a per-beam
  normalisation would break the rotation equivariance of the circular convolution);
* semantic stack and bearing bins: passed unchanged (already in [0, 1]);
* distance stack: standardised with a scalar mean/std [m];
* target: the waypoint class (int64); output: logits -> class by argmax.
"""

from __future__ import annotations

import torch

from bcnav_pipeline.constants import (
    ACTION,
    OBS_BEARING_STACK,
    OBS_DISTANCE_STACK,
    OBS_LIDAR_STACK,
    OBS_SEMANTIC_STACK,
)
from bcnav_pipeline.policies.bc.configuration_bc import BCConfig
from bcnav_pipeline.policies.processor_base import (
    Columns,
    Processor,
    ProcessorError,
    Stats,
    mean_std,
    require,
)


class BCProcessor(Processor):
    config: BCConfig
    input_keys = (OBS_LIDAR_STACK, OBS_SEMANTIC_STACK, OBS_BEARING_STACK, OBS_DISTANCE_STACK)

    @classmethod
    def compute_stats(cls, config: BCConfig, columns: Columns) -> Stats:
        m, n = config.stack_size, config.num_segments
        return {
            OBS_LIDAR_STACK: mean_std(require(columns, OBS_LIDAR_STACK, (m, n))),
            OBS_DISTANCE_STACK: mean_std(require(columns, OBS_DISTANCE_STACK, (m,))),
        }

    def inputs(self, columns: Columns) -> tuple[torch.Tensor, ...]:
        c = self.config
        m, n = c.stack_size, c.num_segments
        lidar = self.standardise(require(columns, OBS_LIDAR_STACK, (m, n)), OBS_LIDAR_STACK)
        semantic = require(columns, OBS_SEMANTIC_STACK, (m, n)).to(torch.float32)
        bearing = require(columns, OBS_BEARING_STACK, (m, c.bearing_bins)).to(torch.float32)
        distance = self.standardise(require(columns, OBS_DISTANCE_STACK, (m,)), OBS_DISTANCE_STACK)
        return lidar, semantic, bearing, distance

    def targets(self, columns: Columns) -> torch.Tensor:
        action = require(columns, ACTION, (1,)).reshape(-1).to(torch.int64)
        if action.numel() and (action.min() < 0 or action.max() >= self.config.num_classes):
            raise ProcessorError(
                f"column {ACTION!r}: classes must be in [0, {self.config.num_classes}), "
                f"got [{int(action.min())}, {int(action.max())}]"
            )
        return action

    def postprocess(self, output: torch.Tensor) -> torch.Tensor:
        return output.argmax(dim=1)

    def probabilities(self, output: torch.Tensor) -> torch.Tensor:
        """Softmax class scores (paper §3.3's output layer)."""
        return torch.softmax(output, dim=1)

    def metrics(self, output: torch.Tensor, target: torch.Tensor) -> dict[str, torch.Tensor]:
        return {"accuracy": (output.argmax(dim=1) == target).to(torch.float32).mean()}
