"""Base of every method's network: what the training loop and evaluation may ask of a model.

A model declares its loss, and optionally a hand-written training step and a compiled eval
forward; the defaults say it has neither, so callers ask instead of probing attributes.
"""

from __future__ import annotations

from typing import Any

import torch
from torch import nn

from bcnav_pipeline.policies.hand_step import HandStep
from bcnav_pipeline.policies.processor_base import Processor


class PolicyModel(nn.Module):
    """An ``nn.Module`` whose ``forward`` maps the processor's inputs to the raw output."""

    @staticmethod
    def loss(output: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """The training loss of a batch (a 0-d tensor)."""
        raise NotImplementedError

    def hand_step(self) -> HandStep | None:
        """The model's autograd-free training step (see :mod:`.hand_step`), or ``None``."""
        return None

    def eval_kernel(self, processor: Processor) -> Any:
        """The model's compiled one-state eval forward, or ``None``: an object whose
        ``logits(...)`` takes a stacked state's numpy arrays (a snapshot of the current weights;
        see :mod:`bcnav_pipeline.policies.bc.eval_kernel_bc`)."""
        return None
