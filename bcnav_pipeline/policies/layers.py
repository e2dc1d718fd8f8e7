"""Small layers shared by the methods."""

from __future__ import annotations

import torch
from torch import nn

_BITS_PER_WORD = 62
_BIT_SHIFTS = torch.arange(_BITS_PER_WORD, dtype=torch.int64)


class FastDropout(nn.Dropout):
    """``nn.Dropout`` with a cheaper mask, drawn from the global torch RNG.

    Same distribution: each unit is kept independently with probability ``1 - p`` and scaled by
    ``1 / (1 - p)``. ``bernoulli_`` costs ~12 ns per element on CPU, a quarter of a BC training
    step; here ``p = 0.5`` (the paper's rate) takes the mask from the bits of
    ``torch.randint(0, 2**62)`` words (62 fair bits per draw, ~3x cheaper again than
    ``torch.rand``), and any other ``p`` compares ``torch.rand`` with ``p``.
    """

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if not self.training or self.p == 0.0:
            return x
        return x * dropout_scale(x.shape, self.p, x.dtype)


def dropout_scale(shape: torch.Size | tuple[int, ...], p: float, dtype: torch.dtype) -> torch.Tensor:
    """The multiplier of one :class:`FastDropout` call: ``0`` or ``1 / (1 - p)`` per element.

    Draws from the global torch RNG exactly as ``FastDropout.forward`` does (a hand-written
    training step that calls this gets the very mask the module would have drawn).
    """
    numel = torch.Size(shape).numel()
    if p == 0.5:
        words = torch.randint(0, 2**_BITS_PER_WORD, (-(-numel // _BITS_PER_WORD),))
        bits = ((words.unsqueeze(1) >> _BIT_SHIFTS) & 1).flatten()[:numel]
        return bits.view(shape).to(dtype) * 2.0
    keep = torch.rand(shape, dtype=dtype) >= p
    return keep.to(dtype) * (1.0 / (1.0 - p))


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
