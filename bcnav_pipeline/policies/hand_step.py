"""Hand-written training steps: forward + backward without autograd, for the tiny paper models.

At the paper's batch size (9) a training step of the bc model is a few hundred thousand
multiply-adds, so autograd's per-op bookkeeping (graph nodes, saved tensors, the backward
engine) and torch's generic convolution kernels cost several times more than the arithmetic.
A :class:`HandStep` computes the same loss and the same parameter gradients (equal to
autograd's within float32 rounding; ``tests/test_policies_hand_step.py`` compares them) with a
few plain tensor ops and compiled numba passes, and the training loop then makes the usual
optimizer step.

Only bc has one (:mod:`bcnav_pipeline.policies.bc.hand_step_bc`): a hand step is kept only where
it makes training steps at least twice as fast as autograd with the same optimizer
(``bcnav bench train --part hand-step`` measures it); the baselines train with autograd.
"""

from __future__ import annotations

from typing import Protocol

import torch


class HandStep(Protocol):
    """One training-mode step of a model, without autograd.

    ``step(*inputs, target)`` returns ``(loss, output)`` (the loss a 0-d tensor, the output
    the model's training-mode output) and sets ``.grad`` of every parameter of the model, in
    place of ``loss.backward()``. Random draws (dropout) come from the global torch RNG.
    ``params`` lists the parameters it sets.
    """

    params: list[torch.nn.Parameter]

    def __call__(self, *inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]: ...


def set_grads(params: list[torch.nn.Parameter], grads: list[torch.Tensor]) -> None:
    """``param.grad = grad`` for each pair (what ``backward`` would leave behind: a contiguous
    gradient; fused Adam reads a strided one as if it were contiguous)."""
    for param, grad in zip(params, grads, strict=True):
        param.grad = grad.contiguous()
