"""Pre/post-processing shared by the methods: dataset stats and normalisation.

A processor turns dataset columns (``dict[str, Tensor]`` keyed by the constants in
:mod:`bcnav_pipeline.constants`, one row per sample) into the model's input tuple and training
target, and turns model outputs back into actions. Normalisation uses stats computed once on the
training data (:meth:`Processor.compute_stats`) and stored in every checkpoint, so a policy loaded
for evaluation preprocesses exactly as during training.

Stats are plain JSON data: ``{name: {"mean": [...], "std": [...], ...}}``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import torch

Stats = dict[str, dict[str, list[float]]]
Columns = Mapping[str, torch.Tensor]

STD_FLOOR = 1e-6
"""Lower bound on a standard deviation so constant features do not divide by zero."""


class ProcessorError(ValueError):
    """Columns that do not match what a method expects."""


def mean_std(x: torch.Tensor, dims: tuple[int, ...] | None = None) -> dict[str, list[float]]:
    """Mean and std over ``dims`` (all dims: one scalar), as JSON lists.

    ``mean_std(torch.tensor([[1., 3.], [1., 3.]]), dims=(0,))`` -> means [1, 3], stds [0+floor].
    """
    x = x.to(torch.float64)
    if dims is None:
        mean, std = x.mean().reshape(1), x.std(unbiased=False).reshape(1)
    else:
        mean, std = x.mean(dim=dims), x.std(dim=dims, unbiased=False)
    return {
        "mean": [float(v) for v in mean.flatten()],
        "std": [float(max(v, STD_FLOOR)) for v in std.flatten()],
    }


def stat_tensors(entry: dict[str, list[float]]) -> tuple[torch.Tensor, torch.Tensor]:
    """The float32 ``(mean, std)`` tensors of a stats ``entry``."""
    return (torch.tensor(entry["mean"], dtype=torch.float32),
            torch.tensor(entry["std"], dtype=torch.float32))


def standardise(x: torch.Tensor, entry: dict[str, list[float]]) -> torch.Tensor:
    """``(x - mean) / std`` with the stats ``entry`` broadcast over the last dim."""
    return standardise_with(x, *stat_tensors(entry))


def standardise_with(x: torch.Tensor, mean: torch.Tensor, std: torch.Tensor) -> torch.Tensor:
    """``(x - mean) / std`` in float32 (what :func:`standardise` computes, given the tensors)."""
    return (x.to(torch.float32) - mean) / std


def unstandardise(x: torch.Tensor, entry: dict[str, list[float]]) -> torch.Tensor:
    mean = torch.tensor(entry["mean"], dtype=torch.float32)
    std = torch.tensor(entry["std"], dtype=torch.float32)
    return x * std + mean


def require(columns: Columns, key: str, shape: tuple[int, ...]) -> torch.Tensor:
    """``columns[key]`` checked to have per-sample ``shape``; clear error otherwise."""
    if key not in columns:
        raise ProcessorError(f"missing column {key!r}; have {sorted(columns)}")
    value = columns[key]
    if tuple(value.shape[1:]) != shape:
        raise ProcessorError(
            f"column {key!r}: expected per-sample shape {shape}, got {tuple(value.shape[1:])}"
        )
    return value


class Processor:
    """Base processor; subclasses implement the methods below.

    ``input_keys``: the columns :meth:`inputs` reads (what an evaluator must provide).
    """

    input_keys: tuple[str, ...] = ()

    def __init__(self, config: Any, stats: Stats) -> None:
        self.config = config
        self.stats = stats

    @property
    def stats(self) -> Stats:
        return self._stats

    @stats.setter
    def stats(self, value: Stats) -> None:
        self._stats = value
        self._stat_tensors: dict[str, tuple[torch.Tensor, torch.Tensor]] = {}

    def standardise(self, x: torch.Tensor, name: str) -> torch.Tensor:
        """:func:`standardise` with ``self.stats[name]``, whose tensors are built once.

        Evaluation calls :meth:`inputs` on one row per control tick, where making the two
        small tensors cost as much as the arithmetic. Assigning ``stats`` resets the cache
        (mutating the lists of an entry in place does not).
        """
        tensors = self._stat_tensors.get(name)
        if tensors is None:
            tensors = self._stat_tensors[name] = stat_tensors(self._stats[name])
        return standardise_with(x, *tensors)

    @classmethod
    def compute_stats(cls, config: Any, columns: Columns) -> Stats:
        raise NotImplementedError

    def inputs(self, columns: Columns) -> tuple[torch.Tensor, ...]:
        """The model's positional inputs for every row of ``columns``."""
        raise NotImplementedError

    def targets(self, columns: Columns) -> torch.Tensor:
        """The training target for every row (in the model's output space)."""
        raise NotImplementedError

    def postprocess(self, output: torch.Tensor) -> torch.Tensor:
        """Model output -> action (class index, or physical v [m/s], omega [rad/s])."""
        raise NotImplementedError

    def metrics(self, output: torch.Tensor, target: torch.Tensor) -> dict[str, torch.Tensor]:
        """Per-epoch figures (means over the rows), e.g. ``accuracy``."""
        raise NotImplementedError
