"""The BC model's eval-mode forward for one stacked state, compiled (no torch per call).

Evaluation asks the bc model for one waypoint class per decision. Through torch, each batch of
one pays the dispatcher's per-op overhead (and inside a rollout its code and the weights leave
the caches between decisions); here it is one numba call on the state's numpy arrays, with the
processor's standardisation folded in. This is the one inference path of bc in evaluation
(:class:`bcnav_pipeline.evaluation.controllers.PolicyChooser`); the eager torch model, which
training optimises, is its reference in the tests:

* the lidar and distance stacks standardised in float32 as
  :func:`~bcnav_pipeline.policies.processor_base.standardise_with` computes them;
* the convolution (circular padding; :class:`BCModel`'s two branches or, with joint channels,
  one over both), bias, max-pool and ReLU, into the dense layer's input in :class:`BCModel`'s
  order (conv units, bearing stack, distance stack);
* the dense hidden layer and its ReLU, where the model has one;
* the dense head.

The arithmetic is float32 like torch's, but summed in another order, so logits agree to
float32 rounding, not bit for bit; ``tests/test_policies_eval_kernel.py``
checks the logits and that the chosen class matches the torch model's on real and random
states. The weights are copied when the kernel is built: a kernel does not see later training.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

import numpy as np
from numba import njit

from bcnav_pipeline.constants import OBS_DISTANCE_STACK, OBS_LIDAR_STACK
from bcnav_pipeline.features import StateStack, bearing_bin, push_state

if TYPE_CHECKING:
    from bcnav_pipeline.policies.bc.modeling_bc import BCModel
    from bcnav_pipeline.policies.processor_base import Processor


class BCWeights(NamedTuple):
    """What the kernel computes with: a snapshot of the model's weights (float32) and the
    processor's scalar standardisation."""

    conv_weight: np.ndarray  # (channels, 2 m / groups, kernel): Conv1d's layout
    conv_bias: np.ndarray  # (channels,)
    hidden_weight: np.ndarray  # (hidden, features); (0, features) without a hidden layer
    hidden_bias: np.ndarray  # (hidden,)
    head_weight: np.ndarray  # (classes, hidden or features)
    head_bias: np.ndarray  # (classes,)
    lidar_mean: np.float32
    lidar_std: np.float32
    distance_mean: np.float32
    distance_std: np.float32
    pool: int  # max-pool window and stride, in segments


class Scratch(NamedTuple):
    """Work arrays of one kernel (float32), reused by every call."""

    padded: np.ndarray  # (2 m, segments + kernel - 1): both branches, circularly padded
    conv: np.ndarray  # (segments,): one output channel before pooling
    features: np.ndarray  # (features,): the dense layers' input
    hidden: np.ndarray  # (hidden,): the hidden layer's output


@njit(cache=True, nogil=True)
def _logits(lidar: np.ndarray, semantic: np.ndarray, bearing: np.ndarray, distance: np.ndarray,
            weights: BCWeights, scratch: Scratch) -> np.ndarray:
    """Logits ``(classes,)`` float32 of one stacked state ``(m, segments)``, ``(m, segments)``,
    ``(m, bins)``, ``(m,)``."""
    padded, conv, features = scratch.padded, scratch.conv, scratch.features
    conv_w = weights.conv_weight
    m, n = lidar.shape
    k = conv_w.shape[2]
    pad = k // 2
    for c in range(m):
        for p in range(n):
            padded[c, pad + p] = (lidar[c, p] - weights.lidar_mean) / weights.lidar_std
            padded[m + c, pad + p] = semantic[c, p]
    for row in range(2 * m):
        for j in range(pad):
            padded[row, j] = padded[row, n + j]
            padded[row, n + pad + j] = padded[row, pad + j]
    channels, inputs = conv_w.shape[0], conv_w.shape[1]
    units = channels * inputs // (2 * m)  # output channels per group
    pool = weights.pool
    windows = n // pool
    for o in range(channels):
        group = o // units
        for p in range(n):
            conv[p] = weights.conv_bias[o]
        for c in range(inputs):
            source = padded[group * inputs + c]
            for j in range(k):
                weight = conv_w[o, c, j]
                for p in range(n):
                    conv[p] += weight * source[p + j]
        for q in range(windows):
            best = conv[q * pool]
            for i in range(1, pool):
                best = max(best, conv[q * pool + i])
            features[o * windows + q] = max(best, np.float32(0.0))
    at = channels * windows
    for c in range(m):
        for b in range(bearing.shape[1]):
            features[at] = bearing[c, b]
            at += 1
    for c in range(m):
        features[at] = (distance[c] - weights.distance_mean) / weights.distance_std
        at += 1
    if weights.hidden_weight.shape[0] == 0:
        return np.dot(weights.head_weight, features) + weights.head_bias
    hidden = scratch.hidden
    hidden[:] = np.dot(weights.hidden_weight, features) + weights.hidden_bias
    for i in range(hidden.size):
        hidden[i] = max(hidden[i], np.float32(0.0))
    return np.dot(weights.head_weight, hidden) + weights.head_bias


@njit(cache=True, nogil=True)
def _push_and_choose(stack_lidar: np.ndarray, stack_semantic: np.ndarray,
                     stack_bearing: np.ndarray, stack_distance: np.ndarray, lidar: np.ndarray,
                     semantic: np.ndarray, bearing_index: int, distance_m: float,
                     weights: BCWeights, scratch: Scratch) -> int:
    """:func:`~bcnav_pipeline.features.push_state` of one state on the stack buffers (in
    place), then the index of the largest of :func:`_logits` (``np.argmax``'s)."""
    push_state(stack_lidar, stack_semantic, stack_bearing, stack_distance, lidar, semantic,
               bearing_index, distance_m)
    return int(np.argmax(_logits(stack_lidar, stack_semantic, stack_bearing, stack_distance,
                                 weights, scratch)))


class BCEvalKernel:
    """``logits(f_l, f_c, f_B, f_D)``: the eval-mode logits of one stacked state (module doc)."""

    def __init__(self, model: BCModel, processor: Processor) -> None:
        import torch

        def snapshot(tensor: torch.Tensor) -> np.ndarray:
            return tensor.detach().to(torch.float32).numpy().copy()

        config = model.config
        stats = processor.stats
        features = model.feature_size(config)
        with torch.no_grad():
            hidden = model.hidden
            self._weights = BCWeights(
                conv_weight=snapshot(model.conv.weight),
                conv_bias=snapshot(model.conv.bias),
                hidden_weight=snapshot(hidden.weight) if hidden is not None
                else np.zeros((0, features), np.float32),
                hidden_bias=snapshot(hidden.bias) if hidden is not None else np.zeros(0, np.float32),
                head_weight=snapshot(model.head.weight),
                head_bias=snapshot(model.head.bias),
                lidar_mean=np.float32(_scalar(stats, OBS_LIDAR_STACK, "mean")),
                lidar_std=np.float32(_scalar(stats, OBS_LIDAR_STACK, "std")),
                distance_mean=np.float32(_scalar(stats, OBS_DISTANCE_STACK, "mean")),
                distance_std=np.float32(_scalar(stats, OBS_DISTANCE_STACK, "std")),
                pool=int(config.pool_size),
            )
        self._shape = (config.stack_size, config.num_segments)
        self._scratch = Scratch(
            padded=np.zeros((2 * config.stack_size, config.num_segments + config.kernel_size - 1),
                            np.float32),
            conv=np.zeros(config.num_segments, np.float32),
            features=np.zeros(features, np.float32),
            hidden=np.zeros(config.hidden_units, np.float32),
        )

    def logits(self, f_l: np.ndarray, f_c: np.ndarray, f_B: np.ndarray, f_D: np.ndarray
               ) -> np.ndarray:
        if f_l.shape != self._shape or f_c.shape != self._shape:
            raise ValueError(f"expected lidar and semantic stacks of shape {self._shape}, got "
                             f"{f_l.shape} and {f_c.shape}")
        return _logits(_f32(f_l), _f32(f_c), _f32(f_B), _f32(f_D), self._weights, self._scratch)

    def push_and_choose(self, stack: StateStack, lidar_m: np.ndarray, semantic: np.ndarray,
                        bearing_rad: float, distance_m: float) -> int:
        """``stack.push(State(...))`` then the most probable class of the pushed stack, in one
        compiled call on the stack's own buffers (the values ``push`` stores, the class
        ``argmax(logits(...))`` gives)."""
        shape = (stack.num_beams,)
        buffers = stack.buffers
        if buffers.f_l.shape != self._shape or np.shape(lidar_m) != shape or \
                np.shape(semantic) != shape:
            raise ValueError(f"expected a stack of shape {self._shape} and lidar and semantic of "
                             f"shape {shape}, got {buffers.f_l.shape}, {np.shape(lidar_m)} and "
                             f"{np.shape(semantic)}")
        return _push_and_choose(
            buffers.f_l, buffers.f_c, buffers.f_B, buffers.f_D, _f32(lidar_m), _f32(semantic),
            bearing_bin(bearing_rad, stack.bearing_bins), float(distance_m), self._weights,
            self._scratch)


def _f32(x: np.ndarray) -> np.ndarray:
    if x.dtype == np.float32 and x.flags.c_contiguous:  # (a rollout's stacks already are)
        return x
    return np.ascontiguousarray(x, dtype=np.float32)


def _scalar(stats: dict, name: str, field: str) -> float:
    """The one value of a scalar stat (the bc processor standardises with scalars)."""
    values = np.asarray(stats[name][field], dtype=np.float32).reshape(-1)
    if values.size != 1:
        raise ValueError(f"stat {name!r} {field}: expected one value, got {values.size}")
    return float(values[0])
