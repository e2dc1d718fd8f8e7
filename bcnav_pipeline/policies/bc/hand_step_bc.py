"""The BC model's training step by hand (see :mod:`bcnav_pipeline.policies.hand_step`).

Forward as :meth:`BCModel.forward` in training mode: circularly padded patches of both
branches (:func:`_patches`), the grouped convolution as one batched matrix product per branch,
then bias, max-pool, ReLU and dropout in one compiled pass (:func:`_pool_relu_dropout`) that
writes the dense layer's input and keeps, per pooled unit, its gradient factor (ReLU's 0/1 x the
dropout multiplier) on the side of its window's maximum; the dense hidden layer and its ReLU
where the model has one; the dense head; softmax cross-entropy (:func:`_softmax_cross_entropy`).
Backward: the dense layers' products, one compiled pass
routing each unit's gradient through its factors (:func:`_unpool_grad`), and the convolution's
weight product. No gradient flows into the inputs.

Layouts: patches ``(2, m * kernel, B * segments)`` per branch (row ``c * kernel + k``, columns
``(b, j, w)`` for segment ``2 w + j``), so the convolution output is
``(channels, B, 2, windows)``. With joint channels the same memory is one group of
``2 m * kernel`` rows (lidar rows, then semantic rows: the order of a ``groups=1`` ``Conv1d``
weight over the concatenated channels). The dropout multiplier (:func:`dropout_multiplier`) is
indexed over ``(B, channels, windows)`` in C order, as ``nn.Dropout`` would lay it over the
pooled units.

Dropout draws its own mask, not ``nn.Dropout``'s: the same distribution (each unit kept with
probability ``1 - p`` and scaled by ``1 / (1 - p)``) from the global torch RNG, but for the
paper's ``p = 0.5`` taken from the bits of ``torch.randint`` words, which is far cheaper than
``bernoulli_`` at this size (``bcnav bench train --part hand-step`` prints both). So a hand step
and ``BCModel.forward`` in training mode draw different masks from the same seed; the tests
compare the hand step with autograd through the model with the hand step's mask.

For a pool other than 2, ``BCModel.hand_step()`` returns ``None`` and training uses autograd.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch
from numba import njit

from bcnav_pipeline.policies.hand_step import set_grads

if TYPE_CHECKING:
    from bcnav_pipeline.policies.bc.modeling_bc import BCModel

POOL = 2
"""The max-pool window the compiled passes handle (the paper's; others train with autograd)."""

_BITS_PER_WORD = 62
"""Fair random bits taken from one ``torch.randint(0, 2**62)`` word."""


def dropout_multiplier(shape: tuple[int, ...], p: float) -> torch.Tensor:
    """The hand step's dropout multiplier: ``0`` or ``1 / (1 - p)`` per element, float32.

    Draws from the global torch RNG as :class:`BCHandStep` does (call it after the same
    ``torch.manual_seed`` to get the mask a step used): for ``p = 0.5`` element ``k`` (C order)
    is 2 x bit ``k % 62`` of word ``k // 62`` of one ``torch.randint(0, 2**62)`` draw; for any
    other ``p`` in (0, 1), ``torch.rand(shape) >= p``; for ``p = 0`` ones (no draw).
    """
    if p == 0.0:
        return torch.ones(shape)
    if p != 0.5:
        return (torch.rand(shape) >= p).to(torch.float32) * (1.0 / (1.0 - p))
    numel = int(np.prod(shape))
    words = torch.randint(0, 2**_BITS_PER_WORD, (-(-numel // _BITS_PER_WORD),))
    multiplier = torch.empty(shape)
    _unpack_dropout(words.numpy(), multiplier.numpy())
    return multiplier


@njit(cache=True, nogil=True)
def _patches(lidar: np.ndarray, semantic: np.ndarray, kernel: int, columns: np.ndarray) -> None:
    """Circularly padded convolution patches of both branches, ``columns (2, m * kernel, B * N)``.

    ``columns[g, c * kernel + k, b * N + j * (N / 2) + w]`` is channel ``c`` of branch ``g``
    (0: lidar, 1: semantic) of row ``b`` at segment ``(2 w + j + k - kernel // 2) mod N``: the
    input under tap ``k`` of output segment ``2 w + j``, grouped by the pool's ``j``.
    """
    batch, stack, segments = lidar.shape
    windows = segments // 2
    pad = kernel // 2
    for g in range(2):
        x = lidar if g == 0 else semantic
        for c in range(stack):
            for k in range(kernel):
                row = c * kernel + k
                for b in range(batch):
                    for j in range(2):
                        start = b * segments + j * windows
                        for w in range(windows):
                            source = 2 * w + j + k - pad
                            if source < 0:
                                source += segments
                            elif source >= segments:
                                source -= segments
                            columns[g, row, start + w] = x[b, c, source]


@njit(cache=True, nogil=True)
def _unpack_dropout(words: np.ndarray, multiplier: np.ndarray) -> None:
    """The p = 0.5 multiplier from random words: 2 x bit ``k % 62`` of word ``k // 62`` at flat
    index ``k`` of ``multiplier`` (a constant-count inner loop: vectorised)."""
    flat = multiplier.reshape(-1)
    n = flat.size
    full = n // _BITS_PER_WORD
    for i in range(full):
        word = words[i]
        base = _BITS_PER_WORD * i
        for bit in range(_BITS_PER_WORD):
            flat[base + bit] = np.float32(2 * ((word >> bit) & 1))
    for k in range(_BITS_PER_WORD * full, n):
        flat[k] = np.float32(2 * ((words[full] >> (k - _BITS_PER_WORD * full)) & 1))


@njit(cache=True, nogil=True)
def _softmax_cross_entropy(logits: np.ndarray, target: np.ndarray, grad: np.ndarray) -> float:
    """Mean cross-entropy of ``logits (B, L)`` (in float64) and its gradient into ``grad``:
    ``(softmax - one_hot) / B``."""
    batch, classes = logits.shape
    total = 0.0
    for b in range(batch):
        top = logits[b, 0]
        for j in range(1, classes):
            top = max(top, logits[b, j])
        norm = 0.0
        for j in range(classes):
            norm += np.exp(np.float64(logits[b, j] - top))
        total += np.log(norm) + top - logits[b, target[b]]
        for j in range(classes):
            grad[b, j] = np.exp(np.float64(logits[b, j] - top)) / norm / batch
        grad[b, target[b]] -= np.float32(1.0 / batch)
    return total / batch


@njit(cache=True, nogil=True)
def _pool_relu_dropout(
    conv: np.ndarray,
    bias: np.ndarray,
    multiplier: np.ndarray,
    tail: np.ndarray,
    features: np.ndarray,
    factor_first: np.ndarray,
    factor_second: np.ndarray,
) -> None:
    """Bias, max-pool 2, ReLU and dropout of ``conv (C, B, 2, windows)`` in one pass.

    ``conv[c, b, j, w]`` is channel ``c`` at segment ``2 w + j`` before its bias. Writes
    ``features[b, c * windows + w]`` (the unit after ReLU and dropout, ``multiplier[b, c, w]``),
    then ``tail (B, extra)`` (the goal features) after the ``C * windows`` units, and the
    unit's gradient factor (ReLU's 0/1 x the multiplier) into ``factor_first`` or
    ``factor_second`` by where its maximum was (the first on ties), 0 into the other. Arithmetic
    on 0/1, not branches or selects of loads: the comparisons are coin flips, and the loop then
    vectorises.
    """
    channels, batch, _, windows = conv.shape
    zero = np.float32(0.0)
    for b in range(batch):
        for c in range(channels):
            offset = c * windows
            bias_c = bias[c]
            for w in range(windows):
                first = conv[c, b, 0, w]
                second = conv[c, b, 1, w]
                scale = multiplier[b, c, w]
                value = max(first, second) + bias_c
                features[b, offset + w] = max(value, zero) * scale
                factor = scale * np.float32(value > zero)
                factor_on_first = factor * np.float32(first >= second)
                factor_first[c, b, w] = factor_on_first
                factor_second[c, b, w] = factor - factor_on_first
        for i in range(tail.shape[1]):
            features[b, channels * windows + i] = tail[b, i]


@njit(cache=True, nogil=True, fastmath={"reassoc", "nsz"})
def _unpool_grad(
    grad_features: np.ndarray,
    factor_first: np.ndarray,
    factor_second: np.ndarray,
    grad_conv: np.ndarray,
    grad_bias: np.ndarray,
) -> None:
    """Backward of :func:`_pool_relu_dropout`: ``grad_conv (C, B, 2, windows)`` and the bias's.

    Each unit's gradient ``grad_features[b, c * windows + w]`` times its factors goes to the
    two segments of its window; ``grad_bias[c]`` sums them (in a fixed, vectorised order).
    """
    channels, batch, _, windows = grad_conv.shape
    grad_bias[:] = 0.0
    for b in range(batch):
        for c in range(channels):
            offset = c * windows
            total = np.float32(0.0)
            for w in range(windows):
                grad = grad_features[b, offset + w]
                grad_first = grad * factor_first[c, b, w]
                grad_second = grad * factor_second[c, b, w]
                grad_conv[c, b, 0, w] = grad_first
                grad_conv[c, b, 1, w] = grad_second
                total += grad_first + grad_second
            grad_bias[c] += total


class BCHandStep:
    """``step(lidar, semantic, bearing, distance, target) -> (loss, logits)``; sets the grads.

    Covers the paper's ``pool_size = 2``, separate branches or joint channels, with or without
    the dense hidden layer (see :func:`supports`). Made once per epoch by the training loop: it
    keeps numpy views of the parameters, which the optimizer updates in place.
    """

    def __init__(self, model: BCModel) -> None:
        config = model.config
        self.model = model
        self.kernel = config.kernel_size
        self.channels = model.conv.out_channels
        self.groups = model.conv.groups
        self.segments = config.num_segments
        self.windows = config.num_segments // POOL
        self.columns_shape = (2, config.stack_size * config.kernel_size)
        self.conv_features = self.channels * self.windows
        self.dense = [model.hidden, model.head] if model.hidden is not None else [model.head]
        self.features = self.dense[0].in_features
        self.dropout = float(model.dropout.p)
        self.params = [model.conv.weight, model.conv.bias]
        for layer in self.dense:
            self.params += [layer.weight, layer.bias]
        self.conv_weight = model.conv.weight.detach().view(self.groups, self.channels // self.groups, -1)
        self.conv_bias = model.conv.bias.detach().numpy()
        self.dense_weights = [(layer.weight.detach(), layer.bias.detach()) for layer in self.dense]

    def __call__(
        self,
        lidar: torch.Tensor,
        semantic: torch.Tensor,
        bearing: torch.Tensor,
        distance: torch.Tensor,
        target: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        batch = len(target)
        columns = torch.empty(*self.columns_shape, batch * self.segments)
        _patches(lidar.numpy(), semantic.numpy(), self.kernel, columns.numpy())
        tail = torch.cat((bearing.flatten(1), distance.flatten(1)), dim=1)
        features, factors = self._features(columns, tail)
        layer_inputs = [features]
        for weight, bias in self.dense_weights[:-1]:
            layer_inputs.append(torch.relu(torch.addmm(bias, layer_inputs[-1], weight.t())))
        head_weight, head_bias = self.dense_weights[-1]
        logits = torch.addmm(head_bias, layer_inputs[-1], head_weight.t())
        grad_logits = torch.empty_like(logits)
        loss = _softmax_cross_entropy(logits.numpy(), target.numpy(), grad_logits.numpy())
        grad_output = grad_logits
        dense_grads = []
        for layer in reversed(range(len(self.dense))):
            dense_grads[:0] = [grad_output.t() @ layer_inputs[layer], grad_output.sum(0)]
            if layer:  # through the hidden layer's ReLU (its output is 0 where its input was <= 0)
                grad_output = (grad_output @ self.dense_weights[layer][0]) * (layer_inputs[layer] > 0)
        grad_features = grad_output @ self.dense_weights[0][0][:, : self.conv_features]
        set_grads(self.params, [*self._conv_grads(grad_features, factors, columns), *dense_grads])
        return torch.tensor(loss, dtype=logits.dtype), logits

    def _features(
        self, columns: torch.Tensor, tail: torch.Tensor
    ) -> tuple[torch.Tensor, tuple[torch.Tensor, torch.Tensor]]:
        """The dense layer's input ``(B, features)`` and the units' gradient factors."""
        batch = len(tail)
        conv = torch.bmm(self.conv_weight, columns.view(self.groups, -1, columns.shape[2]))
        features = torch.empty(batch, self.features)
        factors = (
            torch.empty(self.channels, batch, self.windows),
            torch.empty(self.channels, batch, self.windows),
        )
        multiplier = self._dropout_multiplier((batch, self.channels, self.windows))
        _pool_relu_dropout(
            conv.view(self.channels, batch, POOL, self.windows).numpy(),
            self.conv_bias,
            multiplier.numpy(),
            tail.numpy(),
            features.numpy(),
            factors[0].numpy(),
            factors[1].numpy(),
        )
        return features, factors

    def _dropout_multiplier(self, shape: tuple[int, int, int]) -> torch.Tensor:
        """What dropout multiplies the pooled units ``(B, C, windows)`` by (ones in eval mode)."""
        if not self.model.training:
            return torch.ones(shape)
        return dropout_multiplier(shape, self.dropout)

    def _conv_grads(
        self,
        grad_features: torch.Tensor,
        factors: tuple[torch.Tensor, torch.Tensor],
        columns: torch.Tensor,
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Gradients of the convolution's weight and bias from the dense layer's input's."""
        grad_conv = torch.empty(self.channels, len(grad_features), POOL, self.windows)
        grad_bias = torch.empty(self.channels)
        _unpool_grad(
            grad_features.numpy(), factors[0].numpy(), factors[1].numpy(), grad_conv.numpy(),
            grad_bias.numpy(),
        )
        per_group = grad_conv.view(self.groups, self.channels // self.groups, -1)
        grad_weight_t = torch.bmm(columns.view(self.groups, -1, columns.shape[2]), per_group.transpose(1, 2))
        return grad_weight_t.transpose(1, 2).reshape(self.model.conv.weight.shape), grad_bias


def supports(model: BCModel) -> bool:
    """Whether :class:`BCHandStep` covers ``model``: max-pool of 2, float32."""
    return model.config.pool_size == POOL and model.head.weight.dtype == torch.float32
