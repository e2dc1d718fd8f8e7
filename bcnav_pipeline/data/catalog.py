"""Find, name and summarise the datasets of a project (``<root>/datasets/**``).

A dataset's *name* is its folder relative to ``<root>/datasets``, e.g. ``simple/planner_raw``.
"""

from __future__ import annotations

import json
import logging
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from bcnav_pipeline.constants import ACTION, NUM_WAYPOINTS

from .features import FEATURE_UNITS
from .layout import is_dataset_dir
from .reader import read_episode_records, read_features, read_info, read_provenance
from .stats import load_stored_stats

logger = logging.getLogger(__name__)

DATASETS_DIR = "datasets"


class DatasetNotFoundError(ValueError):
    """A dataset name or path that does not resolve to a dataset folder."""


@dataclass(frozen=True)
class DatasetOverview:
    """One line of ``bcnav dataset list``."""

    name: str
    path: Path
    episodes: int
    frames: int
    fps: int
    sources: dict[str, int] = field(default_factory=dict)
    size_bytes: int = 0


def find_datasets(project_root: Path) -> list[Path]:
    """Every dataset folder under ``<project_root>/datasets``, sorted by name."""
    base = Path(project_root) / DATASETS_DIR
    if not base.is_dir():
        return []
    found = [info.parent.parent for info in base.rglob("meta/info.json")]
    # A dataset nested inside another dataset's folder is not a separate dataset.
    found = [p for p in found if not any(q != p and q in p.parents for q in found)]
    return sorted(found, key=lambda p: str(p.relative_to(base)))


def dataset_name(path: Path, project_root: Path) -> str:
    """``simple/planner_raw`` for ``<root>/datasets/simple/planner_raw``; the path otherwise."""
    try:
        return str(Path(path).resolve().relative_to((Path(project_root) / DATASETS_DIR).resolve()))
    except ValueError:
        return str(path)


def resolve_dataset(name: str | Path, project_root: Path) -> Path:
    """The folder of dataset ``name``: a name under ``datasets/`` or a path to a dataset.

    Raises :class:`DatasetNotFoundError` listing the datasets there are.
    """
    candidates = [Path(project_root) / DATASETS_DIR / str(name), Path(name)]
    if not Path(name).is_absolute():
        candidates.append(Path(project_root) / str(name))
    for candidate in candidates:
        if is_dataset_dir(candidate):
            return candidate
    known = [dataset_name(p, project_root) for p in find_datasets(project_root)]
    hint = (
        f"; datasets here: {', '.join(known)}"
        if known
        else f"; no datasets under {project_root / DATASETS_DIR}"
    )
    raise DatasetNotFoundError(f"no dataset {str(name)!r}{hint}")


def folder_size_bytes(path: Path) -> int:
    """Total size of the files below ``path`` [bytes]."""
    return sum(p.stat().st_size for p in Path(path).rglob("*") if p.is_file())


def overview(path: Path, project_root: Path) -> DatasetOverview:
    """Counts for one dataset, from its metadata only (no frame data is read)."""
    info = read_info(path)
    records = read_episode_records(path)
    sources = Counter(r.metadata.source if r.metadata else "unknown" for r in records)
    return DatasetOverview(
        name=dataset_name(path, project_root),
        path=Path(path),
        episodes=int(info.get("total_episodes", len(records))),
        frames=int(info.get("total_frames", 0)),
        fps=int(info.get("fps", 0)),
        sources=dict(sorted(sources.items())),
        size_bytes=folder_size_bytes(path),
    )


def list_datasets(project_root: Path) -> list[DatasetOverview]:
    """:func:`overview` of every dataset of the project."""
    return [overview(p, project_root) for p in find_datasets(project_root)]


def producing_run(path: Path, project_root: Path) -> dict[str, Any]:
    """``stages/<stage>/run.json`` of the stage whose outputs include the dataset, or ``{}``."""
    name = dataset_name(path, project_root)
    rel = f"{DATASETS_DIR}/{name}"
    for run_file in sorted((Path(project_root) / "stages").glob("*/run.json")):
        try:
            run = json.loads(run_file.read_text())
        except (OSError, json.JSONDecodeError):
            continue
        outputs = [str(o).rstrip("/") for o in run.get("outputs") or []]
        if rel in outputs or any(rel.startswith(o + "/") for o in outputs):
            return run
    return {}


def describe(path: Path, project_root: Path | None = None) -> dict[str, Any]:
    """Everything ``bcnav dataset info`` shows, as JSON-able data.

    Keys: ``name, path, fps, episodes, frames, size_bytes, features`` (dtype, shape, unit),
    ``stats`` (per feature: min/max/mean/std summarised over the feature's dimensions),
    ``sources``, ``worlds``, ``tasks`` (episode counts), ``provenance`` (``meta/bcnav.json``)
    and ``stage_run`` (the producing stage's ``run.json`` facts, when found).
    """
    path = Path(path)
    project_root = Path(project_root) if project_root is not None else path.parent
    info = read_info(path)
    records = read_episode_records(path)
    features = read_features(path, include_defaults=True)
    try:
        stored = load_stored_stats(path)
    except ValueError:
        stored = {}
    metas = [r.metadata for r in records if r.metadata is not None]
    run = producing_run(path, project_root)
    return {
        "name": dataset_name(path, project_root),
        "path": str(path),
        "codebase_version": info.get("codebase_version"),
        "fps": info.get("fps"),
        "episodes": info.get("total_episodes"),
        "frames": info.get("total_frames"),
        "size_bytes": folder_size_bytes(path),
        "features": {
            key: {
                "dtype": ft["dtype"],
                "shape": list(ft["shape"]),
                "unit": feature_unit(key, ft),
                "names": ft.get("names"),
            }
            for key, ft in features.items()
        },
        "stats": {key: _summarise(fields) for key, fields in sorted(stored.items())},
        "sources": dict(sorted(Counter(m.source for m in metas).items())),
        "worlds": dict(sorted(Counter(m.world for m in metas).items())),
        "tasks": dict(sorted(Counter(m.task_id or "(random)" for m in metas).items())),
        "episodes_without_metadata": sum(1 for r in records if r.metadata is None),
        "provenance": read_provenance(path),
        "stage_run": {
            k: run[k]
            for k in ("stage", "git_sha", "git_dirty", "params", "ended_at", "package_versions")
            if k in run
        },
    }


def feature_unit(key: str, ft: dict[str, Any]) -> str:
    """The unit text of ``key``; ``action`` depends on the dataset kind (float v/omega or class)."""
    if key == ACTION:
        if ft["dtype"].startswith("float"):
            return "commanded v [m/s], omega [rad/s]"
        return f"waypoint class index 0..{NUM_WAYPOINTS - 1} (2 m arc, -90..+90 deg)"
    return FEATURE_UNITS.get(key, "")


def _summarise(fields: dict[str, np.ndarray]) -> dict[str, float]:
    out: dict[str, float] = {}
    for name, reduce in (("min", np.min), ("max", np.max), ("mean", np.mean), ("std", np.mean)):
        if name in fields:
            out[name] = float(reduce(np.asarray(fields[name], dtype=np.float64)))
    if "count" in fields:
        out["count"] = float(np.asarray(fields["count"]).reshape(-1)[0])
    return out
