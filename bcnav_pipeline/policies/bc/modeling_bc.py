"""The proposed BC network (paper §3.3): two 1-D conv branches + goal features -> 9 logits."""

from __future__ import annotations

import torch
from torch import nn

from bcnav_pipeline.policies.bc.configuration_bc import BCConfig


def conv_branch(config: BCConfig) -> nn.Sequential:
    """Conv1d (circular padding) -> ReLU -> MaxPool1d -> Dropout -> Flatten.

    Input ``(B, m, num_segments)``; output ``(B, conv_units * num_segments / pool_size)``.
    """
    return nn.Sequential(
        nn.Conv1d(
            config.stack_size,
            config.conv_units,
            config.kernel_size,
            padding=config.kernel_size // 2,
            padding_mode="circular",
        ),
        nn.ReLU(),
        nn.MaxPool1d(config.pool_size),
        nn.Dropout(config.dropout),
        nn.Flatten(),
    )


class BCModel(nn.Module):
    """Waypoint-class logits from the stacked state.

    ``forward(lidar (B, m, 72), semantic (B, m, 72), bearing (B, m, 20), distance (B, m))``
    returns logits ``(B, 9)``; softmax gives the class scores, and the training loss is the
    categorical cross-entropy of paper Eq. 1.
    """

    def __init__(self, config: BCConfig) -> None:
        super().__init__()
        self.config = config
        self.lidar_branch = conv_branch(config)
        self.semantic_branch = conv_branch(config)
        self.head = nn.Linear(self.feature_size(config), config.num_classes)

    @staticmethod
    def feature_size(config: BCConfig) -> int:
        """Width of the concatenated vector that enters the dense layer."""
        conv = config.conv_units * (config.num_segments // config.pool_size)
        return 2 * conv + config.stack_size * config.bearing_bins + config.stack_size

    def forward(
        self,
        lidar: torch.Tensor,
        semantic: torch.Tensor,
        bearing: torch.Tensor,
        distance: torch.Tensor,
    ) -> torch.Tensor:
        features = torch.cat(
            (
                self.lidar_branch(lidar),
                self.semantic_branch(semantic),
                bearing.flatten(1),
                distance.flatten(1),
            ),
            dim=1,
        )
        return self.head(features)

    @staticmethod
    def loss(output: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Categorical cross-entropy (paper Eq. 1), mean over the batch."""
        return nn.functional.cross_entropy(output, target)
