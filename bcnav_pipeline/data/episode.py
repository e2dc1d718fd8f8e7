"""The in-memory episode every stage reads and writes, and its checks against a feature spec.

An :class:`Episode` holds one array per feature key with a leading time axis ``T`` and the
:class:`EpisodeMetadata` that must survive every stage (DESIGN §2).
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from bcnav_pipeline.constants import EPISODE_METADATA_FIELDS, SOURCES

from .features import FeatureSpec

#: Columns LeRobot adds to every frame itself; callers never provide them.
LEROBOT_DEFAULT_KEYS = ("timestamp", "frame_index", "episode_index", "index", "task_index")


@dataclass(frozen=True)
class EpisodeMetadata:
    """Where an episode came from.

    Attributes:
        world: world name (``bcnav_pipeline/worlds/builtin/<world>.yaml``).
        task_id: named task of the world, or ``None`` for a random start/goal pair.
        start: start pose ``(x_m, y_m, yaw_rad)`` in the world frame.
        goal: goal position ``(x_m, y_m)`` in the world frame.
        seed: seed that produced the episode, or ``None`` (e.g. a real recording).
        source: one of :data:`bcnav_pipeline.constants.SOURCES`.
        extra: further JSON-able facts (e.g. recording file, success flag, method).
    """

    world: str
    task_id: str | None
    start: tuple[float, float, float]
    goal: tuple[float, float]
    seed: int | None
    source: str
    extra: dict[str, Any] = field(default_factory=dict)

    def validate(self, where: str = "episode") -> None:
        """Raise ``ValueError`` naming ``where`` and the field if anything is off."""
        if not isinstance(self.world, str) or not self.world:
            raise ValueError(f"{where}: metadata 'world' must be a non-empty string")
        if self.task_id is not None and not isinstance(self.task_id, str):
            raise ValueError(f"{where}: metadata 'task_id' must be a string or None")
        _check_floats(self.start, 3, f"{where}: metadata 'start' (x_m, y_m, yaw_rad)")
        _check_floats(self.goal, 2, f"{where}: metadata 'goal' (x_m, y_m)")
        if self.seed is not None and (isinstance(self.seed, bool) or not _is_int(self.seed)):
            raise ValueError(f"{where}: metadata 'seed' must be an int or None, got {self.seed!r}")
        if self.source not in SOURCES:
            raise ValueError(
                f"{where}: metadata 'source' is {self.source!r}, expected one of {list(SOURCES)}"
            )
        if not isinstance(self.extra, dict):
            raise ValueError(f"{where}: metadata 'extra' must be a dict")
        try:
            json.dumps(self.extra, allow_nan=False)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}: metadata 'extra' is not JSON-able: {exc}") from None

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON-able data (tuples become lists)."""
        return {
            "world": self.world,
            "task_id": self.task_id,
            "start": [float(v) for v in self.start],
            "goal": [float(v) for v in self.goal],
            "seed": None if self.seed is None else int(self.seed),
            "source": self.source,
            "extra": dict(self.extra),
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any], where: str = "episode") -> EpisodeMetadata:
        """Build and validate from :meth:`to_dict` output; a missing field is a ``ValueError``."""
        missing = [name for name in EPISODE_METADATA_FIELDS if name not in data]
        if missing:
            raise ValueError(f"{where}: metadata is missing {missing}")
        unknown = sorted(set(data) - set(EPISODE_METADATA_FIELDS) - {"extra"})
        if unknown:
            raise ValueError(f"{where}: metadata has unknown fields {unknown}")
        meta = cls(
            world=data["world"],
            task_id=data["task_id"],
            start=tuple(float(v) for v in data["start"]),  # type: ignore[arg-type]
            goal=tuple(float(v) for v in data["goal"]),  # type: ignore[arg-type]
            seed=None if data["seed"] is None else int(data["seed"]),
            source=data["source"],
            extra=dict(data.get("extra") or {}),
        )
        meta.validate(where)
        return meta


@dataclass
class Episode:
    """One episode: ``frames[key]`` has shape ``(T, *feature_shape)``.

    ``task`` is the LeRobot task string of every frame; ``None`` derives it from the metadata
    with :func:`task_string`.
    """

    frames: dict[str, np.ndarray]
    metadata: EpisodeMetadata
    task: str | None = None

    @property
    def num_frames(self) -> int:
        """``T``, the length of the time axis (0 for an episode without frames)."""
        if not self.frames:
            return 0
        return len(next(iter(self.frames.values())))


def task_string(metadata: EpisodeMetadata) -> str:
    """The LeRobot task text: what the robot is asked to do, e.g.
    ``"navigate to the goal of task t1 in simple_train"``."""
    if metadata.task_id:
        return f"navigate to the goal of task {metadata.task_id} in {metadata.world}"
    return f"navigate to a random goal in {metadata.world}"


def check_episode(episode: Episode, features: FeatureSpec, where: str) -> dict[str, np.ndarray]:
    """Validate ``episode`` against ``features`` and return its frames cast to the feature dtypes.

    Raises ``ValueError`` naming ``where``, the key and the problem (missing/extra key, shape,
    dtype, a non-finite value with its frame index, inconsistent lengths, bad metadata).
    """
    if not isinstance(episode, Episode):
        raise ValueError(f"{where}: expected an Episode, got {type(episode).__name__}")
    if not isinstance(episode.metadata, EpisodeMetadata):
        raise ValueError(f"{where}: metadata must be an EpisodeMetadata")
    episode.metadata.validate(where)
    if episode.task is not None and (not isinstance(episode.task, str) or not episode.task):
        raise ValueError(f"{where}: task must be a non-empty string or None")
    expected = {k for k in features if k not in LEROBOT_DEFAULT_KEYS}
    given = set(episode.frames)
    if given != expected:
        parts = []
        if expected - given:
            parts.append(f"missing keys {sorted(expected - given)}")
        if given - expected:
            parts.append(f"unexpected keys {sorted(given - expected)}")
        raise ValueError(f"{where}: " + "; ".join(parts))
    lengths = {key: _length(value) for key, value in episode.frames.items()}
    if len(set(lengths.values())) != 1:
        raise ValueError(f"{where}: keys have different numbers of frames {lengths}")
    num_frames = next(iter(lengths.values()))
    if num_frames < 1:
        raise ValueError(f"{where}: episode has no frames")
    cast: dict[str, np.ndarray] = {}
    for key in sorted(expected):
        cast[key] = _cast_feature(np.asarray(episode.frames[key]), features[key], key, where)
    return cast


def _cast_feature(value: np.ndarray, ft: dict[str, Any], key: str, where: str) -> np.ndarray:
    shape = tuple(int(d) for d in ft["shape"])
    num_frames = value.shape[0] if value.ndim else 0
    if shape == (1,) and value.ndim == 1:
        value = value.reshape(num_frames, 1)
    if tuple(value.shape[1:]) != shape:
        raise ValueError(f"{where}: key {key!r} has frame shape {tuple(value.shape[1:])}, expected {shape}")
    dtype = np.dtype(ft["dtype"])
    if np.issubdtype(dtype, np.integer):
        if not (np.issubdtype(value.dtype, np.integer) or value.dtype == np.bool_):
            raise ValueError(f"{where}: key {key!r} must hold integers, got dtype {value.dtype}")
    elif np.issubdtype(dtype, np.floating):
        if not (np.issubdtype(value.dtype, np.number) or value.dtype == np.bool_):
            raise ValueError(f"{where}: key {key!r} must be numeric, got dtype {value.dtype}")
        finite = np.isfinite(value.reshape(num_frames, -1)).all(axis=1)
        if not finite.all():
            bad = int(np.flatnonzero(~finite)[0])
            raise ValueError(f"{where}: key {key!r} has a NaN or infinite value at frame {bad}")
    else:
        raise ValueError(f"{where}: key {key!r} has unsupported dtype {ft['dtype']!r}")
    out = np.ascontiguousarray(value, dtype=dtype)
    if np.issubdtype(dtype, np.floating) and not np.isfinite(out).all():
        raise ValueError(f"{where}: key {key!r} overflows {dtype}")
    return out


def _length(value: Any) -> int:
    array = np.asarray(value)
    return int(array.shape[0]) if array.ndim else 0


def _check_floats(values: Any, size: int, what: str) -> None:
    try:
        floats = [float(v) for v in values]
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be {size} numbers, got {values!r}") from None
    if len(floats) != size:
        raise ValueError(f"{what} must be {size} numbers, got {len(floats)}")
    if not all(math.isfinite(v) for v in floats):
        raise ValueError(f"{what} must be finite, got {floats}")


def _is_int(value: Any) -> bool:
    return isinstance(value, (int, np.integer))
