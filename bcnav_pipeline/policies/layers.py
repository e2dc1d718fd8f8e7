"""Small layers shared by the methods."""

from __future__ import annotations

import torch
from torch import nn


class FastDropout(nn.Dropout):
    """``nn.Dropout`` with the mask drawn by ``torch.rand`` instead of ``bernoulli_``.

    Same distribution (each unit kept with probability ``1 - p``, scaled by ``1 / (1 - p)``) and
    the same global RNG, but ~4x faster on CPU for the small tensors here (``bernoulli_`` costs
    ~12 ns per element, a quarter of a training step of the BC model).
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training or self.p == 0.0:
            return x
        keep = torch.rand_like(x) >= self.p
        return x * keep.to(x.dtype) * (1.0 / (1.0 - self.p))


class FastMaxPool1d(nn.Module):
    """``nn.MaxPool1d(k)`` (window = stride = k, no padding) as a reshape + ``max(dim)``.

    Same values and gradients; with autograd on, ``max_pool1d`` goes through
    ``max_pool2d_with_indices``, whose CPU kernel is slower for these shapes (measured ~1.5x on
    fwd + bwd of ``(9, 128, 72)``).
    """

    def __init__(self, kernel_size: int) -> None:
        super().__init__()
        self.kernel_size = kernel_size

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        length = x.shape[-1] // self.kernel_size * self.kernel_size
        return x[..., :length].unflatten(-1, (-1, self.kernel_size)).max(dim=-1).values

    def extra_repr(self) -> str:
        return f"kernel_size={self.kernel_size}"
