"""Content hashes: of files and folders, of JSON data, of a stage's code, of a whole stage.

A stage's fingerprint is ``{"params": its params slice, "inputs": {path: content hash},
"code": its code version}``; the code version hashes the stage's code files
(:mod:`bcnav_pipeline.pipeline.imports`) by path and content, plus ``Stage.version``.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path
from typing import Any

from bcnav_pipeline.pipeline.imports import CodeGraph, code_graph
from bcnav_pipeline.pipeline.project import Project
from bcnav_pipeline.pipeline.stage import Stage

EXCLUDED_NAMES = ("__pycache__",)


def hash_bytes(data: bytes) -> str:
    return hashlib.blake2b(data, digest_size=16).hexdigest()


def hash_json(data: Any) -> str:
    """Hash of JSON-able ``data`` (keys sorted, so equal data give equal hashes)."""
    return hash_bytes(json.dumps(data, sort_keys=True, separators=(",", ":"), default=str).encode())


def hash_path(path: Path, exclude_names: tuple[str, ...] = EXCLUDED_NAMES) -> str | None:
    """Content hash of a file or a folder tree (names and bytes); None when it is missing."""
    if not path.exists():
        return None
    digest = hashlib.blake2b(digest_size=16)
    files = [path] if path.is_file() else sorted(
        p for p in path.rglob("*") if p.is_file() and not set(p.parts) & set(exclude_names)
    )
    for file in files:
        rel = "." if file == path else file.relative_to(path).as_posix()
        digest.update(rel.encode() + b"\0")
        with file.open("rb") as handle:
            for block in iter(lambda: handle.read(1 << 20), b""):
                digest.update(block)
        digest.update(b"\0")
    return digest.hexdigest()


def code_files(stage: Stage, graph: CodeGraph | None = None) -> list[Path]:
    """The files whose content is the stage's code version (absolute paths, sorted)."""
    return (graph or code_graph()).code_files(stage.module)


def code_file_hashes(stage: Stage, graph: CodeGraph | None = None) -> dict[str, str]:
    """Code file label (``bcnav_pipeline/...`` inside the package, else the file name) ->
    content hash."""
    graph = graph or code_graph()
    top = graph.folder.parent
    hashes = {}
    for path in code_files(stage, graph):
        label = path.relative_to(top).as_posix() if path.is_relative_to(top) else path.name
        hashes[label] = _file_hash(path)
    return dict(sorted(hashes.items()))


def code_version(stage: Stage, graph: CodeGraph | None = None) -> str:
    """Hash of ``stage.version`` and of its code files' labels and bytes."""
    return _code_version(stage.version, code_file_hashes(stage, graph))


def _code_version(version: int, file_hashes: dict[str, str]) -> str:
    parts = [f"version={version}", *(f"{label}:{digest}" for label, digest in file_hashes.items())]
    return hash_bytes("\n".join(parts).encode())


def _file_hash(path: Path) -> str:
    stat = os.stat(path)
    return _cached_file_hash(str(path), stat.st_size, stat.st_mtime_ns)


@functools.lru_cache(maxsize=4096)
def _cached_file_hash(path: str, size: int, mtime_ns: int) -> str:
    return hash_bytes(Path(path).read_bytes())


def stage_fingerprint(project: Project, stage: Stage) -> dict[str, Any]:
    """What the stage's outputs are a function of: params slice, input contents, code (with
    the hash of each code file, so that staleness can name the files that changed)."""
    files = code_file_hashes(stage)
    paths = [*stage.inputs(project.params), *stage.optional_inputs(project.params)]
    return {
        "params": project.params.slice(stage.params),
        "inputs": {p: hash_path(project.root / p) for p in dict.fromkeys(paths)},
        "code": _code_version(stage.version, files),
        "code_files": files,
    }
