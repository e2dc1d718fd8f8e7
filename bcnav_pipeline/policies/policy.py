"""A method's model bundled with its config, processor and dataset stats."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

import torch
from torch import nn

from bcnav_pipeline.policies.config_base import PolicyConfig
from bcnav_pipeline.policies.hand_step import HandStep
from bcnav_pipeline.policies.model_base import PolicyModel
from bcnav_pipeline.policies.processor_base import Columns, Processor, Stats
from bcnav_pipeline.policies.registry import get_method


class Policy(nn.Module):
    """``model`` + ``processor`` of one method.

    ``policy(*inputs)`` runs the raw model (what training optimises);
    :meth:`predict` maps dataset-style columns to actions (what evaluation calls).
    """

    def __init__(self, method: str, config: PolicyConfig, model: PolicyModel, processor: Processor) -> None:
        super().__init__()
        self.method = method
        self.config = config
        self.model = model
        self.processor = processor

    @property
    def stats(self) -> Stats:
        return self.processor.stats

    def forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        return self.model(*inputs)

    def loss(self, output: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        return self.model.loss(output, target)

    def hand_step(self) -> HandStep | None:
        """The model's autograd-free training step, if it has one (:meth:`PolicyModel.hand_step`)."""
        return self.model.hand_step()

    def eval_kernel(self) -> Any:
        """The model's compiled one-state eval forward with this policy's processor, if it has
        one (:meth:`PolicyModel.eval_kernel`)."""
        return self.model.eval_kernel(self.processor)

    @torch.no_grad()
    def predict(self, columns: Columns) -> torch.Tensor:
        """Actions for each row of ``columns``, in eval mode (no dropout).

        ``bc``: waypoint classes ``(B,)`` int64; baselines: ``(B, 2)`` v [m/s], omega [rad/s].
        """
        return self.processor.postprocess(self.eval_forward(*self.processor.inputs(columns)))

    def eval_forward(self, *inputs: torch.Tensor) -> torch.Tensor:
        """``model(*inputs)`` as in eval mode (no dropout), leaving every module's mode as is:
        the model runs as it is when no module is training, else in eval mode for this call."""
        if not any(m.training for m in self.modules()):
            return self.model(*inputs)
        with _eval_mode(self):
            return self.model(*inputs)


@contextmanager
def _eval_mode(module: nn.Module) -> Iterator[None]:
    """Every submodule in eval mode inside the block; each one's own mode restored after."""
    modes = [(m, m.training) for m in module.modules()]
    try:
        module.eval()
        yield
    finally:
        for m, training in modes:  # parents first, so a parent's train() cannot undo a child
            if m.training != training:
                m.train(training)


def default_config(method: str, params: Any | None = None) -> PolicyConfig:
    """The method's config, from ``params`` (a :class:`bcnav_pipeline.config.Params`) if given."""
    config_cls = get_method(method).config_cls()
    return config_cls.from_params(params) if params is not None else config_cls()


def compute_stats(method: str, config: PolicyConfig, columns: Columns) -> Stats:
    """Dataset stats the method's processor normalises with."""
    return get_method(method).processor_cls().compute_stats(config, columns)


def make_policy(method: str, config: PolicyConfig, stats: Stats) -> Policy:
    """Build a freshly initialised policy (seed torch first for reproducible weights)."""
    spec = get_method(method)
    expected = spec.config_cls()
    if not isinstance(config, expected):
        raise TypeError(f"method {method!r} needs a {expected.__name__}, got {type(config).__name__}")
    model = spec.model_cls()(config)
    processor = spec.processor_cls()(config, stats)
    return Policy(method, config, model, processor)
