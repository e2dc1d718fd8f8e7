"""The Pfeiffer et al. (2018) MLP: (sector minima, goal distance, goal angle) -> tanh (v, omega)."""

from __future__ import annotations

import torch
from torch import nn

from bcnav_pipeline.policies.pfeiffer.configuration_pfeiffer import PfeifferConfig
from bcnav_pipeline.policies.model_base import PolicyModel


class PfeifferModel(PolicyModel):
    """``forward(features (B, num_sectors + 2)) -> (B, 2)`` in [-1, 1] (normalised v, omega)."""

    def __init__(self, config: PfeifferConfig) -> None:
        super().__init__()
        self.config = config
        layers: list[nn.Module] = []
        width = config.num_sectors + 2
        for hidden in config.hidden_sizes:
            layers += [nn.Linear(width, hidden), nn.Tanh()]
            width = hidden
        layers += [nn.Linear(width, 2), nn.Tanh()]
        self.net = nn.Sequential(*layers)

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.net(features)

    @staticmethod
    def loss(output: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """L1 loss in the normalised [-1, 1] action space (Pfeiffer et al.)."""
        return nn.functional.l1_loss(output, target)
