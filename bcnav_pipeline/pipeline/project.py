"""A project: a root folder with its validated params, its stages and where their records live.

Each stage keeps its records in ``stages/<stage>/``:

* ``fingerprint.json``: the fingerprint of the outputs in place (and of their units), written
  when a run succeeds;
* ``run.json``: provenance of the outputs in place (git SHA, params, seeds, timings, package
  versions, CPU), written when a run succeeds;
* ``failed.json``: the last failed run (when, error, params, git SHA, command), removed by the
  next successful run.

Opening a project from the command line (finding the root, layering params files, the
built-in stages) is :func:`bcnav_pipeline.project.open_project`.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path
from typing import Any

from bcnav_pipeline.config import Params
from bcnav_pipeline.pipeline.registry import Registry

log = logging.getLogger(__name__)

STAGES_DIRNAME = "stages"
SCRATCH_DIRNAME = ".scratch"
FINGERPRINT_FILE = "fingerprint.json"
RUN_FILE = "run.json"
FAILED_FILE = "failed.json"


@dataclasses.dataclass
class Project:
    """A project root with its validated params and its stage registry."""

    root: Path
    params: Params
    registry: Registry
    params_files: tuple[Path, ...] = ()

    def stage_dir(self, name: str) -> Path:
        return self.root / STAGES_DIRNAME / name

    def fingerprint_path(self, name: str) -> Path:
        return self.stage_dir(name) / FINGERPRINT_FILE

    def scratch_path(self, name: str) -> Path:
        """``stages/<stage>/.scratch/``: work in progress that outlives a killed run."""
        return self.stage_dir(name) / SCRATCH_DIRNAME

    def run_path(self, name: str) -> Path:
        return self.stage_dir(name) / RUN_FILE

    def failure_path(self, name: str) -> Path:
        return self.stage_dir(name) / FAILED_FILE

    def stored_fingerprint(self, name: str) -> dict[str, Any] | None:
        """The fingerprint of the outputs in place; None when never run or unreadable."""
        return _read_record(self.fingerprint_path(name))

    def last_failure(self, name: str) -> dict[str, Any] | None:
        """The record of the stage's last failed run, if it failed after its last success."""
        return _read_record(self.failure_path(name))


def _read_record(path: Path) -> dict[str, Any] | None:
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, json.JSONDecodeError, UnicodeDecodeError) as exc:
        log.warning("%s: unreadable (%s); treated as absent", path, exc)
        return None
    return data if isinstance(data, dict) else None
