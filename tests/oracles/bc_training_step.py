"""The bc training step through autograd: the reference of
:class:`bcnav_pipeline.policies.bc.hand_step_bc.BCHandStep`.

The hand step draws its dropout mask its own way (:func:`hand_step_bc.dropout_multiplier`), so
the reference is :class:`BCModel` with its ``nn.Dropout`` swapped for :class:`HandStepDropout`,
which multiplies by the very mask the hand step would draw from the same RNG state; then
``forward``, the model's loss and ``torch.autograd.grad``.
"""

from __future__ import annotations

import torch
from torch import nn

from bcnav_pipeline.policies.bc import hand_step_bc


class HandStepDropout(nn.Dropout):
    """``nn.Dropout`` drawing the hand step's mask (same distribution, other draws)."""

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training:
            return x
        return x * hand_step_bc.dropout_multiplier(tuple(x.shape), self.p)


def with_hand_step_dropout(model: nn.Module) -> nn.Module:
    """``model`` (a ``BCModel``) with its dropout layer drawing the hand step's masks."""
    model.dropout = HandStepDropout(model.dropout.p)
    return model


def autograd_step(model: nn.Module, inputs: tuple[torch.Tensor, ...], target: torch.Tensor):
    """``(loss, output, grads)`` of one training-mode step through autograd."""
    output = model(*inputs)
    loss = model.loss(output, target)
    return loss.detach(), output.detach(), torch.autograd.grad(loss, list(model.parameters()))
