"""A human demonstration as recorded: a timed pose log in a named world, for a named task.

Every way in (keyboard teleop, the scripted stand-in, CSV/Parquet pose logs, ROS bags) ends as
a :class:`Recording`; ingestion then validates it, resamples it to the control rate and
re-simulates the sensor features. Pure data, no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np


class RecordingError(ValueError):
    """A recording that cannot be used; the message names the file and the reason."""


@dataclass(frozen=True)
class Recording:
    """One demonstration, sample i at time ``t_s[i]``.

    Attributes:
        t_s: (N,) time [s], strictly increasing (any origin).
        x_m, y_m: (N,) position in the world frame [m].
        yaw_rad: (N,) heading, CCW positive from +x [rad] (may be unwrapped or wrapped).
        v_mps, omega_radps: (N,) commanded or measured forward speed [m/s] and yaw rate
            [rad/s], or ``None`` when the log has none (then derived from the poses).
        lidar_m: (N, B) recorded ranges [m] resampled to B beams (beam i at i*360/B deg CCW
            from the heading), or ``None`` (then re-simulated).
        world: world name; task_id: task of that world; source: one of ``SOURCES``.
        origin: where it came from (a file path), used in every error message.
        seed: the seed that produced it (scripted), else ``None``.
        extra: JSON-able facts kept in the episode metadata.
    """

    t_s: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    yaw_rad: np.ndarray
    world: str
    task_id: str
    source: str
    origin: str
    v_mps: np.ndarray | None = None
    omega_radps: np.ndarray | None = None
    lidar_m: np.ndarray | None = None
    seed: int | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.t_s)

    @property
    def poses_xyyaw(self) -> np.ndarray:
        """(N, 3) x [m], y [m], yaw [rad]."""
        return np.stack([self.x_m, self.y_m, self.yaw_rad], axis=1).astype(np.float64)

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0]) if len(self.t_s) else 0.0

    def with_(self, **changes: Any) -> Recording:
        """A copy with some fields replaced."""
        return replace(self, **changes)


def recording_from_arrays(
    t_s: np.ndarray,
    poses_xyyaw: np.ndarray,
    *,
    world: str,
    task_id: str,
    source: str,
    origin: str,
    v_mps: np.ndarray | None = None,
    omega_radps: np.ndarray | None = None,
    lidar_m: np.ndarray | None = None,
    seed: int | None = None,
    extra: dict[str, Any] | None = None,
) -> Recording:
    """A :class:`Recording` from a time vector and an (N, 3) pose array (float64 copies)."""
    poses = np.asarray(poses_xyyaw, dtype=np.float64).reshape(-1, 3)
    as_opt = lambda a: None if a is None else np.asarray(a, dtype=np.float64).copy()
    return Recording(
        t_s=np.asarray(t_s, dtype=np.float64).copy(),
        x_m=poses[:, 0].copy(),
        y_m=poses[:, 1].copy(),
        yaw_rad=poses[:, 2].copy(),
        world=world,
        task_id=task_id,
        source=source,
        origin=origin,
        v_mps=as_opt(v_mps),
        omega_radps=as_opt(omega_radps),
        lidar_m=as_opt(lidar_m),
        seed=seed,
        extra=dict(extra or {}),
    )
