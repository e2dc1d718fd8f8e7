"""PilotNet (Bojarski et al. 2016) made 1-D: five convolutions, dense 100-50-10, (v, omega)."""

from __future__ import annotations

import torch
from torch import nn

from bcnav_pipeline.policies.bojarski.configuration_bojarski import BojarskiConfig
from bcnav_pipeline.policies.model_base import PolicyModel


class BojarskiModel(PolicyModel):
    """``forward(perception (B, 2m, 72)) -> (B, 2)``: normalised (v, omega), unbounded.

    ``convs`` holds the convolutions as ``nn.Conv1d`` layers (their weights, and the readable
    definition: ``dense(convs(x))`` is the model); :meth:`forward` computes the same
    convolutions as matrix products over unfolded windows, channels last, because torch's
    generic kernel for these tiny unpadded strided 1-D convolutions (oneDNN off, see
    :mod:`bcnav_pipeline.torch_kernels`) costs several times the arithmetic in training steps
    and evaluation ticks alike (``bcnav bench train`` prints the rate);
    ``tests/policies/test_policies_models.py`` checks outputs and gradients against the layers.
    """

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
        batch = perception.shape[0]
        hidden = perception.transpose(1, 2)  # (B, length, channels)
        for conv in self.convs[0:-1:2]:  # the Conv1d layers (each followed by its ReLU)
            windows = hidden.unfold(1, conv.kernel_size[0], conv.stride[0])  # (B, L', C, k)
            length = windows.shape[1]
            columns = windows.reshape(batch * length, -1)  # row (b, l'), column c * k + tap
            out = torch.addmm(conv.bias, columns, conv.weight.view(conv.out_channels, -1).t())
            hidden = torch.relu(out).view(batch, length, conv.out_channels)
        return self.dense(hidden.transpose(1, 2).reshape(batch, -1))

    @staticmethod
    def loss(output: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Mean squared error in the normalised action box (PilotNet's loss)."""
        return nn.functional.mse_loss(output, target)
