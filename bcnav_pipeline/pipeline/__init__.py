"""The pipeline machinery: stages, fingerprints, atomic outputs, provenance, the runner.

It imports nothing of bcnav above it but the params schema (:mod:`bcnav_pipeline.config`);
the built-in stages are listed and loaded by :mod:`bcnav_pipeline.stages`.

Modules, one idea each:

* :mod:`.stage`: :class:`Stage` and the errors (:class:`StageInputError`, :class:`StageError`);
* :mod:`.registry`: :class:`Registry`, stages ordered by their data dependencies;
* :mod:`.project`: :class:`Project`, a root with params and stages, and its record files;
* :mod:`.imports`: a stage's code files, from its module's imports (static analysis);
* :mod:`.fingerprint`: content hashes, code versions, a stage's fingerprint;
* :mod:`.context`: :class:`StageContext`, what a running stage sees;
* :mod:`.units`: per-unit reuse (:meth:`StageContext.reuse`);
* :mod:`.outputs`: temporary output folders, the atomic swap, recovery after a kill;
* :mod:`.provenance`: ``run.json``, ``failed.json``, git, package versions, CPU facts;
* :mod:`.status`: up to date or stale, and why;
* :mod:`.runner`: :func:`run_stage`, :func:`run_all`;
* :mod:`.dvc`: ``dvc.yaml`` from the registry.

Stage modules need only::

    from bcnav_pipeline.pipeline import Stage, StageContext, StageInputError, StageError
"""

from bcnav_pipeline.pipeline.context import ProgressBar, ProgressFactory, StageContext, log_progress
from bcnav_pipeline.pipeline.fingerprint import code_files, code_version, hash_path, stage_fingerprint
from bcnav_pipeline.pipeline.outputs import TMP_DIRNAME, recover_interrupted
from bcnav_pipeline.pipeline.project import SCRATCH_DIRNAME, Project
from bcnav_pipeline.pipeline.registry import Registry
from bcnav_pipeline.pipeline.runner import RunResult, run_all, run_stage
from bcnav_pipeline.pipeline.stage import (
    Stage,
    StageError,
    StageInputError,
    StageModuleError,
    UnknownStageError,
)
from bcnav_pipeline.pipeline.status import StageStatus, stale_reasons, status

__all__ = [
    "SCRATCH_DIRNAME",
    "TMP_DIRNAME",
    "ProgressBar",
    "ProgressFactory",
    "Project",
    "Registry",
    "RunResult",
    "Stage",
    "StageContext",
    "StageError",
    "StageInputError",
    "StageModuleError",
    "StageStatus",
    "UnknownStageError",
    "code_files",
    "code_version",
    "hash_path",
    "log_progress",
    "recover_interrupted",
    "run_all",
    "run_stage",
    "stage_fingerprint",
    "stale_reasons",
    "status",
]
