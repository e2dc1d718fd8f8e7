"""Turn episodes into in-memory training tensors (no file I/O: episodes come from the caller).

The training core works on *columns*: ``dict[str, Tensor]`` with one row per sample, keyed by the
constants in :mod:`bcnav_pipeline.constants`, plus the episode id of every row (for stacking
control frames) and, where episodes are segmentation phases of one drive, its demonstration
(for the demonstration-level validation split and the per-epoch phase draw).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np
import torch

from bcnav_pipeline.constants import OBS_LIDAR, OBS_LIDAR_STACK, OBS_SEMANTIC, OBS_SEMANTIC_STACK


class TrainingDataError(ValueError):
    """Training data that cannot be used (empty, inconsistent keys or lengths)."""


@dataclasses.dataclass
class FrameTable:
    """Columns of ``N`` rows and the episode id of each row (rows of an episode are contiguous,
    in time order). ``demo_ids`` names the demonstration each row's episode was cut from where
    several episodes are segmentation phases of one drive; ``None``: every episode its own."""

    columns: dict[str, torch.Tensor]
    episode_ids: torch.Tensor
    demo_ids: torch.Tensor | None = None

    def __len__(self) -> int:
        return int(self.episode_ids.shape[0])

    @property
    def demonstrations(self) -> torch.Tensor:
        """The demonstration of every row (its episode where no ``demo_ids`` are given)."""
        return self.episode_ids if self.demo_ids is None else self.demo_ids

    def select(self, rows: torch.Tensor) -> FrameTable:
        demos = None if self.demo_ids is None else self.demo_ids[rows]
        return FrameTable({k: v[rows] for k, v in self.columns.items()}, self.episode_ids[rows], demos)


@dataclasses.dataclass(frozen=True)
class PhaseChoice:
    """Rows whose episodes are alternative segmentations (phases) of the same demonstrations:
    each epoch trains on one phase of every demonstration, drawn afresh (uniformly), so an
    epoch is one pass over the demonstrations whichever phase it draws."""

    episode_ids: torch.Tensor  # of every row
    phases: torch.Tensor  # the episode ids, grouped by demonstration
    demo_start: torch.Tensor  # first position in ``phases`` of each demonstration
    demo_count: torch.Tensor  # phases of each demonstration

    @classmethod
    def of(cls, table: FrameTable) -> PhaseChoice | None:
        """The choice for ``table``; ``None`` when every demonstration has one episode."""
        if table.demo_ids is None or len(table) == 0:
            return None
        episodes, rows = torch.unique_consecutive(table.episode_ids, return_counts=True)
        demo = table.demo_ids[torch.cumsum(rows, 0) - rows]  # of each episode (its first row)
        order = torch.argsort(demo, stable=True)
        _, counts = torch.unique_consecutive(demo[order], return_counts=True)
        if int(counts.max()) == 1:
            return None
        return cls(table.episode_ids, episodes[order], torch.cumsum(counts, 0) - counts, counts)

    def rows(self, generator: torch.Generator) -> torch.Tensor:
        """Row indices of one drawn phase per demonstration (in row order)."""
        draw = torch.rand(len(self.demo_count), generator=generator, dtype=torch.float64)
        pick = self.demo_start + torch.clamp((draw * self.demo_count).long(), max=self.demo_count - 1)
        return torch.nonzero(torch.isin(self.episode_ids, self.phases[pick])).reshape(-1)


def table_from_frames(
    episodes_frames: Iterable[Mapping[str, Any]], demo_of_episode: list[int] | None = None
) -> FrameTable:
    """Concatenate per-episode frame dicts (``key -> array (T, ...)``) into one table.

    Accepts ``[episode.frames for episode in read_episodes(root)]``; every episode must have the
    same keys. ``demo_of_episode[i]``: the demonstration episode ``i`` was cut from (see
    :class:`FrameTable`). Raises :class:`TrainingDataError` when there are no frames.
    """
    chunks: dict[str, list[torch.Tensor]] = {}
    ids: list[torch.Tensor] = []
    demos: list[torch.Tensor] = []
    keys: set[str] | None = None
    for index, frames in enumerate(episodes_frames):
        if keys is None:
            keys = set(frames)
        elif set(frames) != keys:
            raise TrainingDataError(f"episode {index} has keys {sorted(frames)}, expected {sorted(keys)}")
        lengths = {k: len(v) for k, v in frames.items()}
        if len(set(lengths.values())) > 1:
            raise TrainingDataError(f"episode {index}: keys have different lengths {lengths}")
        length = next(iter(lengths.values()), 0)
        if length == 0:
            continue
        for key, value in frames.items():
            chunks.setdefault(key, []).append(torch.from_numpy(np.array(value, order="C")))
        ids.append(torch.full((length,), index, dtype=torch.int64))
        if demo_of_episode is not None:
            demos.append(torch.full((length,), demo_of_episode[index], dtype=torch.int64))
    if not ids:
        raise TrainingDataError("no frames: the dataset has no (non-empty) episodes")
    demo_ids = torch.cat(demos) if demo_of_episode is not None else None
    return FrameTable({k: torch.cat(v) for k, v in chunks.items()}, torch.cat(ids), demo_ids)


def stack_within_episodes(values: torch.Tensor, episode_ids: torch.Tensor, stack_size: int) -> torch.Tensor:
    """``(N, ...)`` -> ``(N, stack_size, ...)``: row ``i`` holds frames ``i, i-1, ...`` of its
    episode, zeros before the episode's first frame (the paper's zero-initialised stack).

    >>> stack_within_episodes(torch.tensor([1., 2., 3.]), torch.tensor([0, 0, 1]), 2).tolist()
    [[1.0, 0.0], [2.0, 1.0], [3.0, 0.0]]
    """
    slots = [values]
    for lag in range(1, stack_size):
        shifted = torch.zeros_like(values)
        shifted[lag:] = values[:-lag]
        same = torch.zeros(len(values), dtype=torch.bool)
        same[lag:] = episode_ids[lag:] == episode_ids[:-lag]
        shifted[~same] = 0
        slots.append(shifted)
    return torch.stack(slots, dim=1)


def add_control_stacks(table: FrameTable, stack_size: int) -> FrameTable:
    """Add lidar/semantic stacks of consecutive control frames (for the PilotNet baseline)."""
    columns = dict(table.columns)
    for raw, stacked in ((OBS_LIDAR, OBS_LIDAR_STACK), (OBS_SEMANTIC, OBS_SEMANTIC_STACK)):
        if raw in columns and stacked not in columns:
            columns[stacked] = stack_within_episodes(columns[raw], table.episode_ids, stack_size)
    return FrameTable(columns, table.episode_ids, table.demo_ids)


def split_by_episode(
    episode_ids: torch.Tensor, validation_fraction: float, seed: int
) -> tuple[torch.Tensor, torch.Tensor]:
    """Row indices ``(train, validation)``; a seeded share of whole episodes is held out
    (pass :attr:`FrameTable.demonstrations` to hold out whole demonstrations, all their phases).

    At least one episode stays in training; ``validation_fraction == 0`` holds out nothing.
    """
    rows = torch.arange(len(episode_ids))
    unique = torch.unique(episode_ids)
    held = round(validation_fraction * len(unique))
    held = min(held, len(unique) - 1)
    if held <= 0:
        return rows, rows[:0]
    generator = torch.Generator().manual_seed(seed)
    chosen = unique[torch.randperm(len(unique), generator=generator)[:held]]
    is_val = torch.isin(episode_ids, chosen)
    return rows[~is_val], rows[is_val]
