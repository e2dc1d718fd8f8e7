"""Atomic outputs: a stage writes into a temporary folder, renamed into place when it succeeds.

A run's temporary folder is ``.bcnav-tmp/<stage>-<pid>-<random>/``; the stage writes its
outputs under ``new/<path>``. The swap moves each old output aside to ``old/<path>`` and the
new one into place, keeping a journal (``swap.json``) of what was moved aside, so that
:func:`recover_interrupted` can put the old outputs back after a run killed mid-swap.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import os
import shutil
import uuid
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from bcnav_pipeline.pipeline.project import Project
from bcnav_pipeline.pipeline.stage import Stage, StageError

log = logging.getLogger(__name__)

TMP_DIRNAME = ".bcnav-tmp"
NEW_DIRNAME = "new"
OLD_DIRNAME = "old"
JOURNAL_FILE = "swap.json"


def write_json_atomic(path: Path, data: Any) -> None:
    """Write ``data`` as JSON to a temporary file beside ``path``, then rename it into place."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False, default=str) + "\n")
    os.replace(tmp, path)


def new_tmp_root(project: Project, stage: Stage) -> Path:
    """A fresh temporary folder for one run of ``stage``."""
    tmp_root = project.root / TMP_DIRNAME / f"{stage.name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
    tmp_root.mkdir(parents=True)
    return tmp_root


def staged_path(tmp_root: Path, rel: str) -> Path:
    """Where a run writes output ``rel`` before the swap."""
    return tmp_root / NEW_DIRNAME / rel


def carry(source: Path, dest: Path) -> None:
    """Put a copy of file or folder ``source`` at ``dest``: hard links where the file system
    allows (no bytes copied), else real copies. Hard-linked files share their bytes with the
    source, so the stage must not modify them in place."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    if source.is_dir():
        shutil.copytree(source, dest, copy_function=_link_or_copy)
    else:
        _link_or_copy(source, dest)


def _link_or_copy(source: str | Path, dest: str | Path) -> None:
    try:
        os.link(source, dest)
    except OSError:
        shutil.copy2(source, dest)


def _journal_path(tmp_root: Path) -> Path:
    return tmp_root / JOURNAL_FILE


def recover_interrupted(project: Project, stage: Stage) -> None:
    """Undo the leftovers of a run that was killed: restore outputs moved aside mid-swap and
    delete the temporary folders of dead runs."""
    tmp_base = project.root / TMP_DIRNAME
    if not tmp_base.is_dir():
        return
    for tmp_root in sorted(tmp_base.glob(f"{stage.name}-*")):
        journal = _journal_path(tmp_root)
        if journal.exists():
            try:
                moved = json.loads(journal.read_text()).get("moved_aside", [])
            except (OSError, json.JSONDecodeError) as exc:
                raise StageError(
                    f"{journal}: unreadable swap journal of an interrupted run of {stage.name} "
                    f"({exc}); restore the outputs under {tmp_root / OLD_DIRNAME} by hand"
                ) from None
            for rel in moved:
                old = tmp_root / OLD_DIRNAME / rel
                dest = project.root / rel
                if old.exists() and not dest.exists():
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(old, dest)
                    log.warning("restored %s from an interrupted run of %s", rel, stage.name)
        shutil.rmtree(tmp_root, ignore_errors=True)


def swap_into_place(project: Project, stage: Stage, tmp_root: Path) -> None:
    """Move every declared output from ``tmp_root`` into place, journaling what moves aside."""
    outputs = stage.outputs(project.params)
    missing = [rel for rel in outputs if not staged_path(tmp_root, rel).exists()]
    if missing:
        raise StageError(f"stage {stage.name} did not write its declared outputs: {', '.join(missing)}")
    moved: list[str] = []
    journal = _journal_path(tmp_root)
    for rel in outputs:
        dest = project.root / rel
        if dest.exists() or dest.is_symlink():
            old = tmp_root / OLD_DIRNAME / rel
            old.parent.mkdir(parents=True, exist_ok=True)
            moved.append(rel)
            write_json_atomic(journal, {"moved_aside": moved})
            os.replace(dest, old)
        dest.parent.mkdir(parents=True, exist_ok=True)
        os.replace(staged_path(tmp_root, rel), dest)
    journal.unlink(missing_ok=True)


def discard(project: Project, stage: Stage, tmp_root: Path) -> None:
    """Remove a run's temporary folder, first putting back anything a failed swap moved aside."""
    if _journal_path(tmp_root).exists():
        recover_interrupted(project, stage)
    shutil.rmtree(tmp_root, ignore_errors=True)


@contextlib.contextmanager
def stage_lock(project: Project, stage: Stage) -> Iterator[None]:
    """Hold ``stages/<stage>/.lock``: one run of a stage per project at a time."""
    lock_path = project.stage_dir(stage.name) / ".lock"
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with lock_path.open("w") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError as exc:
            raise StageError(f"stage {stage.name} is already running in {project.root}") from exc
        yield
