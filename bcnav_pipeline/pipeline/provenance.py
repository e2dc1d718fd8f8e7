"""Provenance of a stage run: the ``run.json`` of a success, the ``failed.json`` of a failure,
and the facts both carry (git, package versions, CPU, the command line).

``run.json`` always describes the outputs in place: only a successful run writes it. A failed
run writes ``failed.json`` beside it and leaves ``run.json`` and ``fingerprint.json`` as they
were.
"""

from __future__ import annotations

import datetime as dt
import functools
import importlib.metadata
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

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
#: CPU flags that decide which vector kernels numeric libraries dispatch to.
DISPATCH_FLAGS = (
    "sse4_2", "avx", "avx2", "fma", "f16c", "avx512f", "avx512dq", "avx512bw", "avx512vl",
    "avx512_vnni", "avx512_bf16", "amx_tile", "amx_bf16", "neon", "asimd", "sve",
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


@functools.cache
def cpu_facts() -> dict[str, Any]:
    """The CPU model, architecture, core count and which dispatch-relevant flags it has."""
    model, flags = _cpuinfo()
    return {
        "model": model or platform.processor() or None,
        "machine": platform.machine(),
        "logical_cores": os.cpu_count(),
        "flags": [flag for flag in DISPATCH_FLAGS if flag in flags],
    }


def _cpuinfo() -> tuple[str | None, set[str]]:
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return None, set()
    model, flags = None, set()
    for line in text.splitlines():
        key, _, value = line.partition(":")
        key = key.strip()
        if key in ("model name", "Processor", "cpu model") and model is None:
            model = value.strip()
        elif key in ("flags", "Features") and not flags:
            flags = set(value.split())
    return model, flags


def dispatch_levels() -> dict[str, Any]:
    """The instruction-set levels numeric libraries dispatch to in this process, for
    ``run.json`` (e.g. ``{"torch": "AVX2", "numba": "haswell"}``).

    The hook for pinning portable kernels: whoever pins torch / oneDNN / BLAS / numba dispatch
    reports the levels in use here; until then nothing is pinned and this is empty.
    """
    return {}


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
        "cpu": cpu_facts(),
        "dispatch": dispatch_levels(),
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
