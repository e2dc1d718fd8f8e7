"""The one training loop of every method (no file I/O; the caller persists via a callback).

Batch-size-``B`` mini-batch Adam over tensors held in memory. Per epoch the rows (or one
segmentation phase of each demonstration) are drawn and shuffled with a generator seeded from
``(seed, epoch)`` and dropout draws from the global RNG reseeded the same way, so a run is
deterministic on CPU and a resumed run (model + optimizer state restored, ``start_epoch`` set)
reproduces the uninterrupted one exactly.

Speed (measured by ``bcnav bench train``): where the policy has a hand-written step
(:mod:`bcnav_pipeline.policies.hand_step`: forward and backward without autograd, the same loss
and gradients; only bc has one), each batch runs that instead of ``forward`` + ``backward``; the
batches of an epoch are cut from one gathered copy of the shuffled tensors (no DataLoader, no
per-sample Python), the optimizer is ``torch.optim.Adam(fused=True)``, per-step losses and
outputs stay tensors until the epoch ends (no ``.item()`` sync per step), and oneDNN is off for
these tiny convolutions (its per-call setup costs more than the arithmetic).
"""

from __future__ import annotations

import dataclasses
import logging
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Protocol

import torch
from torch import nn

from bcnav_pipeline.policies.hand_step import HandStep
from bcnav_pipeline.torch_kernels import onednn_off
from bcnav_pipeline.training.data import PhaseChoice

logger = logging.getLogger(__name__)

Batch = tuple[tuple[torch.Tensor, ...], torch.Tensor]


class TrainablePolicy(Protocol):
    """What the loop needs of a policy (``bcnav_pipeline.policies.Policy`` satisfies it)."""

    def __call__(self, *inputs: torch.Tensor) -> torch.Tensor: ...
    def loss(self, output: torch.Tensor, target: torch.Tensor) -> torch.Tensor: ...
    def parameters(self) -> Iterable[nn.Parameter]: ...
    def train(self, mode: bool = True) -> nn.Module: ...
    def hand_step(self) -> HandStep | None: ...

    @property
    def training(self) -> bool: ...


@dataclasses.dataclass(frozen=True)
class LoopSettings:
    """Hyper-parameters of one training run.

    Attributes:
        epochs: total epochs (a resumed run continues up to this count).
        batch_size: samples per optimizer step (paper: 9); the last batch may be smaller.
        learning_rate: Adam step size.
        seed: seeds shuffling and dropout of every epoch.
        max_samples_per_epoch: if set, each epoch uses a fresh random subset of at most this
            many training rows (used to cap control-rate data); ``None`` uses every row.
    """

    epochs: int
    batch_size: int = 9
    learning_rate: float = 1e-3
    seed: int = 0
    max_samples_per_epoch: int | None = None


@dataclasses.dataclass
class EpochRecord:
    """Figures of one epoch. ``train_*`` are running figures over the epoch's steps (dropout
    on, as Keras reports them); ``val_*`` are eval-mode figures on the validation rows.
    ``seconds`` is wall-clock time, so it is left out of :meth:`as_row` (the ``log.csv`` row):
    a checkpoint folder's bytes depend on the data, settings and seed only."""

    epoch: int
    train_loss: float
    train_metrics: dict[str, float]
    val_loss: float | None
    val_metrics: dict[str, float]
    samples: int
    seconds: float

    def as_row(self) -> dict[str, float | int | None]:
        row: dict[str, float | int | None] = {"epoch": self.epoch, "train_loss": self.train_loss}
        row.update({f"train_{k}": v for k, v in self.train_metrics.items()})
        row["val_loss"] = self.val_loss
        row.update({f"val_{k}": v for k, v in self.val_metrics.items()})
        row["samples"] = self.samples
        return row


MetricsFn = Callable[[torch.Tensor, torch.Tensor], dict[str, torch.Tensor]]
EpochCallback = Callable[[EpochRecord, torch.optim.Optimizer], None]


def epoch_seed(seed: int, epoch: int) -> int:
    """Seed of epoch ``epoch`` (0-based) of a run seeded ``seed``."""
    return (seed * 1_000_003 + epoch * 7_919) % (2**63 - 1)


def make_optimizer(policy: TrainablePolicy, learning_rate: float) -> torch.optim.Optimizer:
    """``torch.optim.Adam``, fused where torch supports it (faster steps than the default)."""
    params = [p for p in policy.parameters() if p.requires_grad]
    try:
        return torch.optim.Adam(params, lr=learning_rate, fused=True)
    except (RuntimeError, TypeError):  # pragma: no cover - older torch / unsupported device
        return torch.optim.Adam(params, lr=learning_rate, foreach=True)


def epoch_batches(
    inputs: Sequence[torch.Tensor],
    targets: torch.Tensor,
    batch_size: int,
    generator: torch.Generator,
    max_samples: int | None = None,
    phases: PhaseChoice | None = None,
) -> tuple[list[Batch], torch.Tensor]:
    """Shuffled batches of one epoch (views into one gathered copy) and the targets in order:
    of every row, or of one drawn phase per demonstration (``phases``)."""
    if phases is None:
        order = torch.randperm(len(targets), generator=generator)
    else:
        rows = phases.rows(generator)
        order = rows[torch.randperm(len(rows), generator=generator)]
    if max_samples is not None:
        order = order[:max_samples]
    xs = [x[order].split(batch_size) for x in inputs]
    ys = targets[order]
    batches = [(tuple(parts[:-1]), parts[-1]) for parts in zip(*xs, ys.split(batch_size))]
    return batches, ys


def hand_step_of(policy: TrainablePolicy, params: list[torch.Tensor]) -> HandStep | None:
    """The policy's autograd-free step if it sets the gradients of exactly ``params``."""
    step = policy.hand_step()
    if step is None or {id(p) for p in step.params} != {id(p) for p in params}:
        return None
    return step


def _run_steps(
    policy: TrainablePolicy,
    optimizer: torch.optim.Optimizer,
    batches: list[Batch],
    use_hand_step: bool = True,
) -> tuple[torch.Tensor, torch.Tensor]:
    """One optimizer step per batch; returns (per-step losses * batch size, all outputs)."""
    losses: list[torch.Tensor] = []
    outputs: list[torch.Tensor] = []
    params = [p for group in optimizer.param_groups for p in group["params"]]
    hand_step = hand_step_of(policy, params) if use_hand_step else None
    with torch.no_grad():
        sizes = torch.tensor([float(len(yb)) for _, yb in batches])
    for xb, yb in batches:
        if hand_step is not None:
            loss, output = hand_step(*xb, yb)
        else:
            output = policy(*xb)
            loss = policy.loss(output, yb)
            optimizer.zero_grad()
            loss.backward()
        optimizer.step()
        losses.append(loss.detach())
        outputs.append(output.detach())
    return torch.stack(losses) * sizes, torch.cat(outputs)


@torch.no_grad()
def evaluate(
    policy: TrainablePolicy,
    inputs: Sequence[torch.Tensor],
    targets: torch.Tensor,
    metrics: MetricsFn | None = None,
) -> tuple[float, dict[str, float]]:
    """Eval-mode loss and metrics over all rows."""
    was_training = policy.training
    policy.train(False)
    try:
        output = policy(*inputs)
        loss = float(policy.loss(output, targets))
        figures = {k: float(v) for k, v in (metrics(output, targets) if metrics else {}).items()}
    finally:
        policy.train(was_training)
    return loss, figures


def fit(
    policy: TrainablePolicy,
    train: tuple[Sequence[torch.Tensor], torch.Tensor],
    settings: LoopSettings,
    *,
    validation: tuple[Sequence[torch.Tensor], torch.Tensor] | None = None,
    metrics: MetricsFn | None = None,
    optimizer: torch.optim.Optimizer | None = None,
    start_epoch: int = 0,
    on_epoch_end: EpochCallback | None = None,
    use_hand_step: bool = True,
    phases: PhaseChoice | None = None,
) -> list[EpochRecord]:
    """Train ``policy`` in place from ``start_epoch`` to ``settings.epochs``.

    ``train`` and ``validation`` are ``(inputs, targets)`` with the model's positional inputs
    (already normalised by the method's processor). ``optimizer`` defaults to
    :func:`make_optimizer`; pass the restored one to resume. ``on_epoch_end(record, optimizer)``
    runs after every epoch (checkpointing, logging, progress). ``use_hand_step=False`` trains
    with autograd even where the policy has a hand-written step (for comparisons). ``phases``:
    the training rows are segmentation phases of demonstrations, and each epoch trains on one
    drawn phase of each (:class:`~bcnav_pipeline.training.data.PhaseChoice`).
    """
    inputs, targets = train
    if len(targets) == 0:
        raise ValueError("no training rows")
    if optimizer is None:
        optimizer = make_optimizer(policy, settings.learning_rate)
    records: list[EpochRecord] = []
    with onednn_off():
        for epoch in range(start_epoch, settings.epochs):
            started = time.perf_counter()
            seed = epoch_seed(settings.seed, epoch)
            generator = torch.Generator().manual_seed(seed)
            torch.manual_seed(seed)
            batches, ordered_targets = epoch_batches(
                inputs, targets, settings.batch_size, generator, settings.max_samples_per_epoch,
                phases,
            )
            policy.train(True)
            weighted_losses, outputs = _run_steps(policy, optimizer, batches, use_hand_step)
            samples = len(ordered_targets)
            train_metrics = (
                {k: float(v) for k, v in metrics(outputs, ordered_targets).items()} if metrics else {}
            )
            val_loss, val_metrics = None, {}
            if validation is not None and len(validation[1]):
                val_loss, val_metrics = evaluate(policy, validation[0], validation[1], metrics)
            record = EpochRecord(
                epoch=epoch + 1,
                train_loss=float(weighted_losses.sum()) / samples,
                train_metrics=train_metrics,
                val_loss=val_loss,
                val_metrics=val_metrics,
                samples=samples,
                seconds=time.perf_counter() - started,
            )
            records.append(record)
            logger.debug("epoch %d: %s", record.epoch, record.as_row())
            if on_epoch_end is not None:
                on_epoch_end(record, optimizer)
    return records
