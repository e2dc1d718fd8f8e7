"""Resampling a recording to the control rate (pure numpy).

Frames lie at ``t0 + k / rate_hz`` for every k with ``t0 + k / rate_hz <= t_end`` (t0 = first
sample). Position is interpolated linearly, yaw linearly on the unwrapped angle (then wrapped
to (-pi, pi]), a logged v / omega linearly. Without a logged v / omega they are derived from the
resampled poses: ``v_k`` is the displacement from frame k to k+1 projected on the heading of
frame k, divided by the frame period; ``omega_k`` the wrapped yaw change over the period; the
last frame repeats the previous value (0 for a single frame). Lidar (if recorded) takes the
nearest earlier-or-equal sample (scans are not interpolated).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bcnav_pipeline.demos.recording import Recording
from bcnav_pipeline.features import wrap_angle_rad


@dataclass(frozen=True)
class ControlRateTrack:
    """A recording at the control rate: frame k at ``t_s[k]``."""

    t_s: np.ndarray  # (T,) [s] from the first sample
    poses_xyyaw: np.ndarray  # (T, 3) [m, m, rad], yaw wrapped
    v_mps: np.ndarray  # (T,)
    omega_radps: np.ndarray  # (T,)
    lidar_m: np.ndarray | None  # (T, B) or None


def _derived_controls(poses: np.ndarray, period_s: float) -> tuple[np.ndarray, np.ndarray]:
    n = len(poses)
    v = np.zeros(n)
    omega = np.zeros(n)
    if n < 2:
        return v, omega
    d = np.diff(poses[:, :2], axis=0)
    yaw = poses[:-1, 2]
    v[:-1] = (d[:, 0] * np.cos(yaw) + d[:, 1] * np.sin(yaw)) / period_s
    omega[:-1] = np.asarray(wrap_angle_rad(np.diff(poses[:, 2]))) / period_s
    v[-1], omega[-1] = v[-2], omega[-2]
    return v, omega


def resample_to_rate(rec: Recording, rate_hz: float) -> ControlRateTrack:
    """The recording at ``rate_hz`` (module docstring). The recording must be validated.

    >>> from bcnav_pipeline.demos.recording import recording_from_arrays
    >>> rec = recording_from_arrays([0.0, 1.0], [[0, 0, 0], [1, 0, 0]], world="w",
    ...                             task_id="t", source="csv", origin="x.csv")
    >>> track = resample_to_rate(rec, 4.0)
    >>> track.t_s.tolist(), track.poses_xyyaw[:, 0].tolist(), track.v_mps.tolist()
    ([0.0, 0.25, 0.5, 0.75, 1.0], [0.0, 0.25, 0.5, 0.75, 1.0], [1.0, 1.0, 1.0, 1.0, 1.0])
    """
    if rate_hz <= 0:
        raise ValueError(f"rate_hz must be positive, got {rate_hz}")
    t = rec.t_s - rec.t_s[0]
    period_s = 1.0 / rate_hz
    count = int(np.floor(t[-1] * rate_hz + 1e-9)) + 1
    t_new = np.arange(count) * period_s
    x = np.interp(t_new, t, rec.x_m)
    y = np.interp(t_new, t, rec.y_m)
    yaw = np.asarray(wrap_angle_rad(np.interp(t_new, t, np.unwrap(rec.yaw_rad))))
    poses = np.stack([x, y, np.atleast_1d(yaw)], axis=1)
    if rec.v_mps is not None and rec.omega_radps is not None:
        v = np.interp(t_new, t, rec.v_mps)
        omega = np.interp(t_new, t, rec.omega_radps)
    else:
        v, omega = _derived_controls(poses, period_s)
    lidar = None
    if rec.lidar_m is not None:
        idx = np.clip(np.searchsorted(t, t_new + 1e-9, side="right") - 1, 0, len(t) - 1)
        lidar = np.asarray(rec.lidar_m)[idx]
    return ControlRateTrack(t_s=t_new, poses_xyyaw=poses, v_mps=v, omega_radps=omega, lidar_m=lidar)
