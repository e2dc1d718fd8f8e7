"""Hand-written training steps: forward + backward without autograd, for the tiny paper models.

At the paper's batch size (9) a training step of these models is a few hundred thousand
multiply-adds, so autograd's per-op bookkeeping (graph nodes, saved tensors, the backward
engine) and torch's generic convolution kernels cost several times more than the arithmetic.
A :class:`HandStep` computes the same loss and the same parameter gradients (equal to
autograd's within float32 rounding; ``tests/test_policies_hand_step.py`` compares them) with a
few dozen plain tensor ops (and, for BC, a few compiled numba passes), and the training loop
then makes the usual optimizer step.

Shared here: the protocol, a 1-D convolution's patches on channels-last activations
``(B, L, C)`` and their adjoint.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch
from numba import njit


class HandStep(Protocol):
    """One training-mode step of a model, without autograd.

    ``step(*inputs, target)`` returns ``(loss, output)`` (the loss a 0-d tensor, the output
    the model's training-mode output) and sets ``.grad`` of every parameter of the model, in
    place of ``loss.backward()``. Random draws (dropout) come from the global torch RNG in the
    order the model's ``forward`` makes them. ``params`` lists the parameters it sets.
    """

    params: list[torch.nn.Parameter]

    def __call__(self, *inputs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]: ...


def set_grads(params: list[torch.nn.Parameter], grads: list[torch.Tensor]) -> None:
    """``param.grad = grad`` for each pair (what ``backward`` would leave behind)."""
    for param, grad in zip(params, grads, strict=True):
        param.grad = grad


def conv1d_columns(x: torch.Tensor, kernel: int, stride: int) -> torch.Tensor:
    """Patches of channels-last ``x (B, L, C)``: ``(B * L_out, C * kernel)``, channel-major.

    Row ``b * L_out + l`` holds ``x[b, l * stride + k, c]`` at column ``c * kernel + k``, the
    order of a ``Conv1d`` weight ``(C_out, C, kernel)`` flattened to ``(C_out, C * kernel)``.
    """
    patches = x.unfold(1, kernel, stride)  # (B, L_out, C, kernel), a view
    return patches.reshape(-1, patches.shape[2] * kernel)


def conv1d_input_grad(
    grad_columns: torch.Tensor, batch: int, length: int, channels: int, kernel: int, stride: int
) -> torch.Tensor:
    """Adjoint of :func:`conv1d_columns`: sums patch gradients back onto ``(B, L, C)``.

    One compiled pass where numba is present (the torch form below is ``kernel`` strided adds,
    each a separate op).
    """
    grad_x = grad_columns.new_zeros(batch, length, channels)
    length_out = grad_columns.shape[0] // batch
    if grad_columns.is_contiguous():
        _columns_to_input(grad_columns.numpy(), length_out, kernel, stride, grad_x.numpy())
        return grad_x
    patches = grad_columns.view(batch, length_out, channels, kernel)
    for k in range(kernel):
        stop = k + (length_out - 1) * stride + 1
        grad_x[:, k:stop:stride] += patches[..., k]
    return grad_x


@njit(cache=True, nogil=True)
def _columns_to_input(
    grad_columns: np.ndarray, length_out: int, kernel: int, stride: int, grad_x: np.ndarray
) -> None:
    """``grad_x[b, l * stride + k, c] += grad_columns[b * length_out + l, c * kernel + k]``."""
    batch, _, channels = grad_x.shape
    for b in range(batch):
        for out in range(length_out):
            row = b * length_out + out
            for c in range(channels):
                for k in range(kernel):
                    grad_x[b, out * stride + k, c] += grad_columns[row, c * kernel + k]
