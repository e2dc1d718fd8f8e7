"""Finished jobs kept on disk, so that a killed run resumes instead of starting over.

A :class:`ResultStore` is a folder with one pickle per finished job (``job-<index>.pkl``,
written to a temporary name and renamed, so a kill leaves whole files only). Each file holds
the job's key as well as its result: a file whose key is not the job's at that index (another
plan) or that cannot be read is ignored, and the job runs again. The folder must be private to
one plan of jobs; a stage gets one from ``ctx.scratch_dir()`` (keyed by its fingerprint).
"""

from __future__ import annotations

import logging
import os
import pickle
import uuid
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from bcnav_pipeline.parallel.job_runner import JobRunner

logger = logging.getLogger(__name__)


class ResultStore:
    """Results of finished jobs in ``folder``, by job index and key."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)

    def _path(self, index: int) -> Path:
        return self.folder / f"job-{index:06d}.pkl"

    def save(self, index: int, key: str, result: Any) -> None:
        """Keep ``result`` of job ``index`` (whose key is ``key``), atomically."""
        path = self._path(index)
        tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
        with tmp.open("wb") as handle:
            pickle.dump({"key": key, "result": result}, handle, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)

    def load(self, index: int, key: str) -> tuple[bool, Any]:
        """``(True, result)`` when job ``index`` with ``key`` is stored, else ``(False, None)``."""
        path = self._path(index)
        try:
            with path.open("rb") as handle:
                stored = pickle.load(handle)
        except FileNotFoundError:
            return False, None
        except Exception as exc:  # noqa: BLE001 - an unreadable file is a job to run again
            logger.warning("%s: unreadable (%s); the job runs again", path, exc)
            return False, None
        if not isinstance(stored, dict) or stored.get("key") != key:
            return False, None
        return True, stored["result"]


def map_resumable[J, R](
    runner: JobRunner,
    fn: Callable[[J], R],
    jobs: Sequence[J],
    store: ResultStore,
    key: Callable[[J], str],
    *,
    costs: Sequence[float] | None = None,
    on_done: Callable[[int, R], Any] | None = None,
) -> tuple[list[R], int]:
    """:meth:`JobRunner.map` that takes the results ``store`` already holds instead of running
    those jobs, and saves every other result as soon as it arrives. ``on_done(index, result)``
    is called for every job: first for the stored ones, then as the others finish. Returns the
    results in job order and how many came from the store."""
    results: dict[int, R] = {}
    for index, job in enumerate(jobs):
        found, result = store.load(index, key(job))
        if found:
            results[index] = result
            if on_done is not None:
                on_done(index, result)
    missing = [i for i in range(len(jobs)) if i not in results]

    def finished(position: int, result: R) -> None:
        index = missing[position]
        store.save(index, key(jobs[index]), result)
        if on_done is not None:
            on_done(index, result)

    computed = runner.map(fn, [jobs[i] for i in missing],
                          costs=None if costs is None else [costs[i] for i in missing],
                          on_done=finished)
    results.update(zip(missing, computed))
    return [results[i] for i in range(len(jobs))], len(jobs) - len(missing)
