"""The proposed BC network (paper §3.3): a 1-D convolution over lidar and semantics + goal
features -> 9 logits."""

from __future__ import annotations

import torch
from torch import nn

from bcnav_pipeline.policies.bc import eval_kernel_bc, hand_step_bc
from bcnav_pipeline.policies.bc.configuration_bc import BCConfig
from bcnav_pipeline.policies.model_base import PolicyModel
from bcnav_pipeline.policies.processor_base import Processor


class BCModel(PolicyModel):
    """Waypoint-class logits from the stacked state.

    ``forward(lidar (B, m, 72), semantic (B, m, 72), bearing (B, m, 20), distance (B, m))``
    returns logits ``(B, 9)``; softmax gives the class scores, and the training loss is the
    categorical cross-entropy of paper Eq. 1.

    With ``config.joint_channels`` (the default) the convolution is one Conv1d(2m -> 64, circular
    padding) -> ReLU -> MaxPool -> Dropout -> Flatten over the lidar and semantic channels
    together. Without it, the lidar branch and the semantic branch (each Conv1d(m -> 64)) run as
    *one* grouped convolution with ``groups=2``: output channels 0..63 are the lidar branch
    (they see only the lidar channels), 64..127 the semantic branch, exactly two separate
    branches computed with half the kernel calls. With ``config.hidden_units`` a dense ReLU
    layer precedes the output layer.
    """

    def __init__(self, config: BCConfig) -> None:
        super().__init__()
        self.config = config
        self.conv = nn.Conv1d(
            2 * config.stack_size,
            self.conv_channels(config),
            config.kernel_size,
            padding=config.kernel_size // 2,
            padding_mode="circular",
            groups=1 if config.joint_channels else 2,
        )
        self.relu = nn.ReLU()
        self.pool = nn.MaxPool1d(config.pool_size)
        self.dropout = nn.Dropout(config.dropout)
        self.flatten = nn.Flatten()
        width = self.feature_size(config)
        self.hidden = nn.Linear(width, config.hidden_units) if config.hidden_units else None
        self.head = nn.Linear(config.hidden_units or width, config.num_classes)

    @staticmethod
    def conv_channels(config: BCConfig) -> int:
        """Output channels of the convolution: one branch of ``conv_units``, or two."""
        return config.conv_units if config.joint_channels else 2 * config.conv_units

    @classmethod
    def feature_size(cls, config: BCConfig) -> int:
        """Width of the concatenated vector that enters the dense layer(s)."""
        conv = cls.conv_channels(config) * (config.num_segments // config.pool_size)
        return conv + config.stack_size * config.bearing_bins + config.stack_size

    def branches(self, lidar: torch.Tensor, semantic: torch.Tensor) -> torch.Tensor:
        """The pooled conv units, flattened: ``(B, conv_channels * num_segments / pool_size)``."""
        x = torch.cat((lidar, semantic), dim=1)
        return self.flatten(self.dropout(self.relu(self.pool(self.conv(x)))))

    def forward(
        self,
        lidar: torch.Tensor,
        semantic: torch.Tensor,
        bearing: torch.Tensor,
        distance: torch.Tensor,
    ) -> torch.Tensor:
        features = torch.cat((self.branches(lidar, semantic), bearing.flatten(1), distance.flatten(1)), dim=1)
        if self.hidden is not None:
            features = self.relu(self.hidden(features))
        return self.head(features)

    def hand_step(self) -> hand_step_bc.BCHandStep | None:
        """This model's training step without autograd (same loss and gradients, its own dropout
        draw); ``None`` where it does not apply (see :func:`hand_step_bc.supports`)."""
        return hand_step_bc.BCHandStep(self) if hand_step_bc.supports(self) else None

    def eval_kernel(self, processor: Processor) -> eval_kernel_bc.BCEvalKernel:
        """This model's compiled eval-mode forward for one stacked state, the processor's
        standardisation included (a snapshot of the weights)."""
        return eval_kernel_bc.BCEvalKernel(self, processor)

    @staticmethod
    def loss(output: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Categorical cross-entropy (paper Eq. 1), mean over the batch."""
        return nn.functional.cross_entropy(output, target)
