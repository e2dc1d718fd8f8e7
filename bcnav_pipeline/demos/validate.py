"""Checks a recording must pass before it is ingested (pure, no I/O).

In order: at least two samples, finite values, strictly increasing time, no teleport jump
between consecutive samples (``max_jump_m``), a plausible speed (``max_speed_mps``, from the
poses and from a logged ``v``), every pose inside the world's rectangle, and at least one full
segment of ``displacement_m`` (else the demonstration gives no training sample). The first
failure raises :class:`RecordingError` ``"<origin>: <reason>"``.
"""

from __future__ import annotations

import numpy as np

from bcnav_pipeline.demos.recording import Recording, RecordingError
from bcnav_pipeline.transforms.segment import cut_by_displacement
from bcnav_pipeline.worlds.model import World

_SPEED_SLACK = 1e-9


def _fail(rec: Recording, reason: str) -> None:
    raise RecordingError(f"{rec.origin}: {reason}")


def validate_recording(
    rec: Recording,
    world: World,
    *,
    max_speed_mps: float,
    max_jump_m: float,
    displacement_m: float,
) -> None:
    """Raise :class:`RecordingError` naming ``rec.origin`` and the first problem found."""
    if rec.world != world.name:
        _fail(rec, f"recording is for world {rec.world!r}, checked against {world.name!r}")
    if rec.task_id not in world.tasks:
        _fail(rec, f"world {world.name!r} has no task {rec.task_id!r} "
                   f"(tasks: {', '.join(sorted(world.tasks))})")
    n = len(rec)
    if n < 2:
        _fail(rec, f"needs at least 2 samples, has {n}")
    columns = {"t": rec.t_s, "x": rec.x_m, "y": rec.y_m, "yaw": rec.yaw_rad}
    if rec.v_mps is not None:
        columns["v"] = rec.v_mps
    if rec.omega_radps is not None:
        columns["omega"] = rec.omega_radps
    for name, values in columns.items():
        if len(values) != n:
            _fail(rec, f"column {name} has {len(values)} samples, expected {n}")
        bad = np.flatnonzero(~np.isfinite(values))
        if len(bad):
            _fail(rec, f"column {name} is not finite at sample {int(bad[0])}")
    if rec.lidar_m is not None and not np.isfinite(rec.lidar_m).all():
        _fail(rec, "lidar ranges contain NaN or infinite values")
    dt = np.diff(rec.t_s)
    if (dt <= 0).any():
        i = int(np.flatnonzero(dt <= 0)[0])
        _fail(rec, f"time is not strictly increasing at sample {i + 1} "
                   f"(t={rec.t_s[i]:.6g} s then {rec.t_s[i + 1]:.6g} s)")
    step_m = np.hypot(np.diff(rec.x_m), np.diff(rec.y_m))
    if (step_m > max_jump_m).any():
        i = int(np.argmax(step_m > max_jump_m))
        _fail(rec, f"teleport jump of {step_m[i]:.3f} m between samples {i} and {i + 1} "
                   f"(max_jump_m={max_jump_m:g})")
    speed_mps = step_m / dt
    if (speed_mps > max_speed_mps + _SPEED_SLACK).any():
        i = int(np.argmax(speed_mps))
        _fail(rec, f"implausible speed {speed_mps[i]:.3f} m/s between samples {i} and {i + 1} "
                   f"(max_speed_mps={max_speed_mps:g})")
    if rec.v_mps is not None and (np.abs(rec.v_mps) > max_speed_mps + _SPEED_SLACK).any():
        i = int(np.argmax(np.abs(rec.v_mps)))
        _fail(rec, f"implausible logged speed v={rec.v_mps[i]:.3f} m/s at sample {i} "
                   f"(max_speed_mps={max_speed_mps:g})")
    width_m, depth_m = world.size_xy_m
    outside = (rec.x_m < 0) | (rec.x_m > width_m) | (rec.y_m < 0) | (rec.y_m > depth_m)
    if outside.any():
        i = int(np.argmax(outside))
        _fail(rec, f"pose ({rec.x_m[i]:.2f}, {rec.y_m[i]:.2f}) at sample {i} lies outside world "
                   f"{world.name!r} (0..{width_m:g} x 0..{depth_m:g} m)")
    starts, _, _ = cut_by_displacement(np.stack([rec.x_m, rec.y_m], axis=1), displacement_m)
    if len(starts) == 0:
        span_m = float(np.max(np.hypot(rec.x_m - rec.x_m[0], rec.y_m - rec.y_m[0])))
        _fail(rec, f"no full {displacement_m:g} m segment (the robot gets at most {span_m:.2f} m "
                   "from its start)")
