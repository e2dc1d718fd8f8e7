"""Provenance of a stage run: the ``run.json`` of a success, the ``failed.json`` of a failure,
and the facts both carry (git, package versions, CPU, the command line).

``run.json`` always describes the outputs in place: only a successful run writes it. A failed
run writes ``failed.json`` beside it and leaves ``run.json`` and ``fingerprint.json`` as they
were.
"""

from __future__ import annotations

import datetime as dt
import importlib.metadata
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

from bcnav_pipeline.portability import describe as describe_platform

TRACKED_PACKAGES = (
    "bcnav",
    "numpy",
    "scipy",
    "pandas",
    "torch",
    "lerobot",
    "datasets",
    "pybullet",
    "pydantic",
    "typer",
    "numba",
)


def now_utc() -> str:
    return dt.datetime.now(dt.timezone.utc).isoformat()


def git_sha(root: Path) -> str | None:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def git_dirty(root: Path) -> bool | None:
    try:
        out = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=root, capture_output=True, text=True, timeout=10,
        )
    except (OSError, subprocess.TimeoutExpired):
        return None
    return bool(out.stdout.strip()) if out.returncode == 0 else None


def package_versions() -> dict[str, str | None]:
    versions: dict[str, str | None] = {"python": platform.python_version()}
    for name in TRACKED_PACKAGES:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def code_state(root: Path) -> dict[str, Any]:
    """Git SHA and dirty flag of the checkout at ``root``."""
    return {"git_sha": git_sha(root), "git_dirty": git_dirty(root)}


def run_record(
    *,
    stage: str,
    root: Path,
    reasons: list[str],
    params_files: list[str],
    fingerprint: dict[str, Any],
    outputs: list[str],
    seeds: dict[str, Any],
    records: dict[str, Any],
    units: dict[str, list[str]],
    started_at: str,
    duration_s: float,
) -> dict[str, Any]:
    """The ``run.json`` of a successful run."""
    return {
        "stage": stage,
        "status": "succeeded",
        "reasons": reasons,
        **code_state(root),
        "params_files": params_files,
        "params": fingerprint["params"],
        "seeds": seeds,
        "records": records,
        "units": units,
        "inputs": fingerprint["inputs"],
        "outputs": outputs,
        "code_version": fingerprint["code"],
        "package_versions": package_versions(),
        "platform": describe_platform(),
        "started_at": started_at,
        "ended_at": now_utc(),
        "duration_s": round(duration_s, 3),
        "command": sys.argv,
    }


def failure_record(
    *,
    stage: str,
    root: Path,
    error: BaseException,
    reasons: list[str],
    params_files: list[str],
    params: dict[str, Any],
    records: dict[str, Any],
    started_at: str,
    duration_s: float,
) -> dict[str, Any]:
    """The ``failed.json`` of a failed run (``records``: what the stage recorded before it
    failed)."""
    return {
        "stage": stage,
        "status": "failed",
        "failed_at": now_utc(),
        "error": f"{type(error).__name__}: {error}",
        "reasons": reasons,
        **code_state(root),
        "params_files": params_files,
        "params": params,
        "records": records,
        "started_at": started_at,
        "duration_s": round(duration_s, 3),
        "command": sys.argv,
    }
