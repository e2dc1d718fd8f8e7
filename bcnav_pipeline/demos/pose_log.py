"""CSV and Parquet pose logs: the common recording form (read and write).

Columns (one row per sample, any sample rate): ``t`` [s], ``x`` [m], ``y`` [m], ``yaw`` [rad,
CCW from the world's +x], optionally ``v`` [m/s] and ``omega`` [rad/s] (both or neither). The
unit-suffixed names ``t_s, x_m, y_m, yaw_rad, v_mps, omega_radps`` are accepted as well. The
world and task are not in the file: they come from where the file lies
(:mod:`bcnav_pipeline.demos.layout`) or from the caller.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from bcnav_pipeline.demos.recording import Recording, RecordingError, recording_from_arrays

POSE_LOG_SUFFIXES = (".csv", ".parquet")
REQUIRED_COLUMNS = ("t", "x", "y", "yaw")
OPTIONAL_COLUMNS = ("v", "omega")
_ALIASES = {"t_s": "t", "x_m": "x", "y_m": "y", "yaw_rad": "yaw", "v_mps": "v",
            "omega_radps": "omega"}


def _read_table(path: Path) -> pd.DataFrame:
    try:
        if path.suffix == ".csv":
            return pd.read_csv(path)
        if path.suffix == ".parquet":
            return pd.read_parquet(path)
    except (OSError, ValueError, pd.errors.ParserError) as exc:
        raise RecordingError(f"{path}: cannot read pose log: {exc}") from None
    raise RecordingError(f"{path}: not a pose log (expected {', '.join(POSE_LOG_SUFFIXES)})")


def read_pose_log(path: Path, *, world: str, task_id: str, source: str = "csv") -> Recording:
    """Read a CSV/Parquet pose log; missing or non-numeric columns raise RecordingError."""
    path = Path(path)
    table = _read_table(path).rename(columns=lambda c: _ALIASES.get(str(c).strip(), str(c).strip()))
    missing = [c for c in REQUIRED_COLUMNS if c not in table.columns]
    if missing:
        raise RecordingError(f"{path}: missing column(s) {', '.join(missing)} "
                             f"(has {', '.join(map(str, table.columns))})")
    has_controls = [c in table.columns for c in OPTIONAL_COLUMNS]
    if any(has_controls) and not all(has_controls):
        raise RecordingError(f"{path}: columns v and omega come together; only one is present")
    wanted = list(REQUIRED_COLUMNS) + (list(OPTIONAL_COLUMNS) if all(has_controls) else [])
    arrays = {}
    for column in wanted:
        values = pd.to_numeric(table[column], errors="coerce").to_numpy(dtype=np.float64)
        raw = table[column]
        bad = np.flatnonzero(np.isnan(values) & raw.notna().to_numpy())
        if len(bad):
            raise RecordingError(f"{path}: column {column} is not numeric at row {int(bad[0])} "
                                 f"({raw.iloc[int(bad[0])]!r})")
        arrays[column] = values
    poses = np.stack([arrays["x"], arrays["y"], arrays["yaw"]], axis=1)
    return recording_from_arrays(
        arrays["t"], poses, world=world, task_id=task_id, source=source, origin=str(path),
        v_mps=arrays.get("v"), omega_radps=arrays.get("omega"),
    )


def recording_table(rec: Recording) -> pd.DataFrame:
    """The pose-log table of a recording (v, omega only when it has both)."""
    data = {"t": rec.t_s, "x": rec.x_m, "y": rec.y_m, "yaw": rec.yaw_rad}
    if rec.v_mps is not None and rec.omega_radps is not None:
        data["v"] = rec.v_mps
        data["omega"] = rec.omega_radps
    return pd.DataFrame(data)


def write_pose_log(rec: Recording, path: Path) -> Path:
    """Write ``rec`` as CSV or Parquet (by the suffix of ``path``); returns ``path``."""
    path = Path(path)
    if path.suffix not in POSE_LOG_SUFFIXES:
        raise ValueError(f"{path}: pose logs end in {' or '.join(POSE_LOG_SUFFIXES)}")
    path.parent.mkdir(parents=True, exist_ok=True)
    table = recording_table(rec)
    if path.suffix == ".csv":
        table.to_csv(path, index=False, float_format="%.9g")
    else:
        table.to_parquet(path, index=False)
    return path
