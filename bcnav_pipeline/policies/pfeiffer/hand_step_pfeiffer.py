"""The Pfeiffer MLP's training step by hand (see :mod:`bcnav_pipeline.policies.hand_step`).

Forward: four dense layers, each followed by tanh, keeping every activation; L1 loss.
Backward: ``sign(out - target) / numel``, then per layer tanh's derivative from its output
and the two matrix products (none into the inputs). The same ops autograd runs, without its
bookkeeping (~1.5x faster steps; the arithmetic and Adam's update of 370k weights remain).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from torch import nn
from torch.nn import functional

from bcnav_pipeline.policies.hand_step import set_grads

if TYPE_CHECKING:
    from bcnav_pipeline.policies.pfeiffer.modeling_pfeiffer import PfeifferModel


class PfeifferHandStep:
    """``step(features, target) -> (loss, output)``; sets the grads."""

    def __init__(self, model: PfeifferModel) -> None:
        self.layers = [layer for layer in model.net if isinstance(layer, nn.Linear)]
        self.params = [p for layer in self.layers for p in (layer.weight, layer.bias)]

    def __call__(self, features: torch.Tensor, target: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        with torch.no_grad():
            activations = [features]
            for layer in self.layers:
                activations.append(torch.tanh(torch.addmm(layer.bias, activations[-1], layer.weight.t())))
            output = activations[-1]
            loss = functional.l1_loss(output, target)
            grad = torch.sign(output - target).div_(output.numel())
            grads: list[torch.Tensor] = []
            for index in range(len(self.layers) - 1, -1, -1):
                layer = self.layers[index]
                grad = torch.ops.aten.tanh_backward(grad, activations[index + 1])
                grads[:0] = [grad.t() @ activations[index], grad.sum(0)]
                if index:
                    grad = grad @ layer.weight
        set_grads(self.params, grads)
        return loss, output


def supports(model: PfeifferModel) -> bool:
    """Whether :class:`PfeifferHandStep` covers ``model``: dense layers each followed by tanh."""
    modules = list(model.net)
    pairs = zip(modules[0::2], modules[1::2], strict=False)
    return len(modules) % 2 == 0 and all(
        isinstance(a, nn.Linear) and isinstance(b, nn.Tanh) for a, b in pairs
    )
