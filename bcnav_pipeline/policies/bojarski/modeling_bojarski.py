"""PilotNet (Bojarski et al. 2016) made 1-D: five convolutions, dense 100-50-10, (v, omega)."""

from __future__ import annotations

import torch
from torch import nn

from bcnav_pipeline.policies.bojarski.configuration_bojarski import BojarskiConfig
from bcnav_pipeline.policies.model_base import PolicyModel


class BojarskiModel(PolicyModel):
    """``forward(perception (B, 2m, 72)) -> (B, 2)``: normalised (v, omega), unbounded."""

    def __init__(self, config: BojarskiConfig) -> None:
        super().__init__()
        self.config = config
        convs: list[nn.Module] = []
        channels = 2 * config.stack_size
        for out, kernel, stride in zip(config.conv_channels, config.kernel_sizes, config.strides):
            convs += [nn.Conv1d(channels, out, kernel, stride=stride), nn.ReLU()]
            channels = out
        self.convs = nn.Sequential(*convs, nn.Flatten())
        dense: list[nn.Module] = []
        width = channels * config.conv_length()
        for hidden in config.dense_sizes:
            dense += [nn.Linear(width, hidden), nn.ReLU()]
            width = hidden
        dense.append(nn.Linear(width, 2))
        self.dense = nn.Sequential(*dense)

    def forward(self, perception: torch.Tensor) -> torch.Tensor:
        return self.dense(self.convs(perception))

    @staticmethod
    def loss(output: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Mean squared error in the normalised action box (PilotNet's loss)."""
        return nn.functional.mse_loss(output, target)
