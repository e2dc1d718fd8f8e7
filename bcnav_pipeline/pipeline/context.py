"""What a running stage sees: its params, its inputs, where to write, records, progress, reuse."""

from __future__ import annotations

import contextlib
import logging
import os
import shutil
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any, Protocol

from bcnav_pipeline.pipeline.fingerprint import hash_json, hash_path
from bcnav_pipeline.pipeline.outputs import staged_path
from bcnav_pipeline.pipeline.project import Project
from bcnav_pipeline.pipeline.stage import Stage, StageError, path_covers, path_within
from bcnav_pipeline.pipeline.units import UnitLedger

log = logging.getLogger(__name__)


class ProgressBar(Protocol):
    def advance(self, amount: int = 1) -> None: ...


class ProgressFactory(Protocol):
    def __call__(self, description: str, total: int | None) -> contextlib.AbstractContextManager[ProgressBar]: ...


class _LogProgress:
    """Progress as log lines every ~10 %, for non-interactive runs."""

    def __init__(self, description: str, total: int | None) -> None:
        self.description, self.total, self.done, self._next = description, total, 0, 0.1

    def advance(self, amount: int = 1) -> None:
        self.done += amount
        if self.total and self.done / self.total >= self._next:
            log.info("%s: %d/%d", self.description, self.done, self.total)
            self._next += 0.1


@contextlib.contextmanager
def log_progress(description: str, total: int | None) -> Iterator[ProgressBar]:
    yield _LogProgress(description, total)


class StageContext:
    """What a stage sees: params, where its inputs are, where to write its outputs.

    Built by the runner for one run of one stage; ``fingerprint`` is the stage's fingerprint for
    this run and ``previous_units`` the units of the last successful run (see :meth:`reuse`);
    ``parent`` is another project's root and the units of its last successful run of the same
    stage, from which units that the last run here cannot give are carried (a study
    sub-project reuses the main project's units).
    """

    def __init__(
        self,
        project: Project,
        stage: Stage,
        tmp_root: Path,
        progress: ProgressFactory = log_progress,
        fingerprint: Mapping[str, Any] | None = None,
        previous_units: Mapping[str, Any] | None = None,
        parent: tuple[Path, Mapping[str, Any]] | None = None,
    ) -> None:
        self.project = project
        self.stage = stage
        self.params = project.params
        self.root = project.root
        self.tmp_root = tmp_root
        self.records: dict[str, Any] = {}
        self.seeds: dict[str, Any] = {}
        self._progress = progress
        self._inputs = [*stage.inputs(project.params), *stage.optional_inputs(project.params)]
        self._outputs = list(stage.outputs(project.params))
        self._fingerprint = dict(fingerprint or {})
        self._input_hashes: dict[str, str | None] = dict(self._fingerprint.get("inputs") or {})
        self.units = UnitLedger(stage.name, str(self._fingerprint.get("code", "")), previous_units or {},
                                parent=parent)

    @property
    def workers(self) -> int:
        return max(1, os.cpu_count() or 1)

    def input_path(self, rel: str) -> Path:
        """The location of a declared input (reading undeclared paths would break caching)."""
        self._check_input(rel)
        return self.root / rel

    def output_path(self, rel: str) -> Path:
        """A fresh temporary location for a declared output; its parent folder exists."""
        self._check_output(rel)
        path = staged_path(self.tmp_root, rel)
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    def scratch_dir(self) -> Path:
        """A folder for work in progress that outlives a killed run (finished jobs, say), at
        ``stages/<stage>/.scratch/<hash of the fingerprint>/``: a rerun with the same
        fingerprint finds what the killed run left, a run with another fingerprint gets an
        empty folder (the others are deleted). The runner deletes it when the stage succeeds."""
        key = hash_json(self._fingerprint)
        base = self.project.scratch_path(self.stage.name)
        if base.is_dir():
            for other in base.iterdir():
                if other.name != key:
                    shutil.rmtree(other, ignore_errors=True)
        path = base / key
        path.mkdir(parents=True, exist_ok=True)
        return path

    def record(self, key: str, value: Any) -> None:
        """A JSON-able fact of this run for ``run.json`` (counts, wall-clock figures)."""
        self.records[key] = value

    def record_seed(self, key: str, value: Any) -> None:
        self.seeds[key] = value

    def progress(self, description: str, total: int | None = None) -> contextlib.AbstractContextManager[ProgressBar]:
        return self._progress(description, total)

    # -- per-unit reuse ---------------------------------------------------------------------

    def input_hash(self, rel: str) -> str | None:
        """Content hash of a declared input (or of a path inside one); a declared input's hash
        is the one the stage's fingerprint already computed."""
        if not any(path_within(rel, p) for p in self._inputs):
            raise StageError(f"stage {self.stage.name}: {rel} is not a declared input or inside one")
        if rel not in self._input_hashes:
            self._input_hashes[rel] = hash_path(self.root / rel)
        return self._input_hashes[rel]

    def params_slice(self, exclude: Iterable[str] = ()) -> dict[str, Any]:
        """The stage's params slice without the keys in ``exclude``, typically the keys that
        only enumerate units (``train.seeds``) and so are no part of any one unit's result."""
        excluded = set(exclude)
        unknown = excluded - set(self.stage.params)
        if unknown:
            raise StageError(f"stage {self.stage.name}: {sorted(unknown)} are not in its params slice")
        return self.params.slice([k for k in self.stage.params if k not in excluded])

    def reuse(self, unit_key: str, unit_fingerprint: Mapping[str, Any], outputs: Sequence[str]) -> bool:
        """Declare a unit of work; True when its outputs were carried over from the last run.

        ``unit_key`` names the unit within the stage (e.g. ``"simple/bc/seed-0"``).
        ``unit_fingerprint`` is JSON-able data holding everything the unit's result depends on
        besides the stage's code, which is added here with the key: its params (usually
        :meth:`params_slice` minus the keys that only enumerate units, plus the unit's own
        entries) and the content hashes of its own inputs (:meth:`input_hash`). ``outputs`` are
        the project-relative paths the unit writes: declared outputs or paths inside them.

        Returns True when the last successful run of this stage recorded a unit with this key
        and an equal fingerprint, and its outputs are still in place with the content that run
        left: they are then already in this run's output area (as hard links or copies; do not
        modify them) and the unit must not be computed. Returns False otherwise: the stage
        computes the unit and writes every one of ``outputs`` through :meth:`output_path`.

        Either way the unit is recorded: a successful run stores every declared unit's
        fingerprint with the stage's fingerprint, and ``run.json`` lists the units reused and
        computed. A run started with reuse off (``bcnav stage run --no-reuse``) computes every
        unit.
        """
        for rel in outputs:
            self._check_output(rel)
        return self.units.reuse(unit_key, unit_fingerprint, outputs, self.root, self.tmp_root)

    # -- checks -----------------------------------------------------------------------------

    def _check_input(self, rel: str) -> None:
        if not any(path_covers(p, rel) for p in self._inputs):
            raise StageError(f"stage {self.stage.name} reads undeclared input {rel}")

    def _check_output(self, rel: str) -> None:
        if not any(path_within(rel, p) for p in self._outputs):
            raise StageError(f"stage {self.stage.name} writes undeclared output {rel}")
