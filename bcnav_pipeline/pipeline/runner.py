"""Running stages: one stage if it is stale, or every stale stage and all downstream of it.

A run may name a *parent* project (the data-efficiency study runs one sub-project per demo
count with the main project as parent): a stale stage whose fingerprint equals the one the
parent's outputs were made with takes them over (hard links) instead of running, and a stage
that does run carries over the parent's units whose digest it shares (:mod:`.units`).

A stage writes into a temporary folder (``ctx.output_path``); only when it returns are its
outputs renamed into place (:mod:`.outputs`), then its fingerprint and ``run.json`` written. A
stage that raises or is killed leaves the previous outputs, fingerprint and ``run.json`` as
they were; a raised failure is recorded in ``stages/<stage>/failed.json`` (:mod:`.provenance`).
"""

from __future__ import annotations

import dataclasses
import json
import logging
import shutil
import time
from collections.abc import Callable, Collection

from bcnav_pipeline.pipeline.context import ProgressFactory, StageContext, log_progress
from bcnav_pipeline.pipeline.fingerprint import stage_fingerprint
from bcnav_pipeline.pipeline.outputs import (
    carry,
    discard,
    new_tmp_root,
    recover_interrupted,
    stage_lock,
    staged_path,
    swap_into_place,
    write_json_atomic,
)
from bcnav_pipeline.pipeline.project import Project
from bcnav_pipeline.pipeline.provenance import failure_record, now_utc, run_record
from bcnav_pipeline.pipeline.stage import StageInputError, path_covers
from bcnav_pipeline.pipeline.status import stale_reasons, status

log = logging.getLogger(__name__)


@dataclasses.dataclass
class RunResult:
    name: str
    status: str  # "ran", "skipped", "carried" (taken over from the parent project), "failed"
    reasons: list[str]
    duration_s: float = 0.0
    error: str | None = None


def _check_inputs_exist(project: Project, name: str) -> None:
    stage = project.registry.get(name)
    missing = [p for p in stage.inputs(project.params) if not (project.root / p).exists()]
    if not missing:
        return
    producers = project.registry.producers(project.params)
    upstream = sorted({producers[o] for o in producers for p in missing if path_covers(o, p)})
    hint = f"; run {', '.join(upstream)} first" if upstream else "; no stage writes it, so it must be provided"
    raise StageInputError(f"stage {name}: missing input(s) {', '.join(missing)}{hint}")


def run_stage(
    project: Project,
    name: str,
    force: bool = False,
    progress: ProgressFactory = log_progress,
    why: list[str] | None = None,
    reuse: bool = True,
    parent: Project | None = None,
) -> RunResult:
    """Run one stage if it is stale (or ``force``); outputs land atomically.

    ``why`` adds reasons decided by the caller (e.g. an upstream stage reran). ``reuse=False``
    recomputes every unit of work instead of carrying unchanged ones over
    (:meth:`StageContext.reuse`). ``parent``: a project whose outputs of this stage are taken
    over when they were made with the same fingerprint, and whose units are reused (module
    docstring)."""
    stage = project.registry.get(name)
    with stage_lock(project, stage):
        recover_interrupted(project, stage)
        fingerprint = stage_fingerprint(project, stage)
        reasons = stale_reasons(project, stage, fingerprint) + list(why or [])
        if not reasons and not force:
            log.info("%s: up to date, skipped", name)
            return RunResult(name, "skipped", [])
        if force and not reasons:
            reasons = ["forced"]
        _check_inputs_exist(project, name)
        parent_stored = (parent.stored_fingerprint(name) or {}) if parent is not None and reuse else {}
        if parent is not None and _same_fingerprint(parent_stored, fingerprint) \
                and all((parent.root / p).exists() for p in stage.outputs(project.params)):
            return _take_over(project, parent, stage, parent_stored, reasons)
        stored = project.stored_fingerprint(name) or {}
        previous_units = (stored.get("units") or {}) if reuse else {}
        tmp_root = new_tmp_root(project, stage)
        ctx = StageContext(project, stage, tmp_root, progress, fingerprint, previous_units,
                           parent=(parent.root, parent_stored.get("units") or {}) if parent_stored else None)
        started_at = now_utc()
        t0 = time.perf_counter()
        log.info("%s: running (%s)", name, "; ".join(reasons))
        try:
            stage.run(ctx)
            units = ctx.units.close(tmp_root)
            swap_into_place(project, stage, tmp_root)
            write_json_atomic(project.fingerprint_path(name), {**fingerprint, "units": units})
            write_json_atomic(project.run_path(name), run_record(
                stage=name, root=project.root, reasons=reasons,
                params_files=[str(p) for p in project.params_files], fingerprint=fingerprint,
                outputs=stage.outputs(project.params), seeds=ctx.seeds, records=ctx.records,
                units=ctx.units.summary(), started_at=started_at,
                duration_s=time.perf_counter() - t0,
            ))
            project.failure_path(name).unlink(missing_ok=True)
            shutil.rmtree(project.scratch_path(name), ignore_errors=True)
        except BaseException as exc:
            duration_s = time.perf_counter() - t0
            discard(project, stage, tmp_root)
            write_json_atomic(project.failure_path(name), failure_record(
                stage=name, root=project.root, error=exc, reasons=reasons,
                params_files=[str(p) for p in project.params_files],
                params=fingerprint["params"], records=ctx.records, started_at=started_at,
                duration_s=duration_s,
            ))
            log.error("%s: failed after %.1f s: %s", name, duration_s, exc)
            raise
        discard(project, stage, tmp_root)
        duration_s = time.perf_counter() - t0
        log.info("%s: done in %.1f s", name, duration_s)
        return RunResult(name, "ran", reasons, duration_s)


_COMPARED = ("params", "inputs", "code")


def _same_fingerprint(stored: dict, current: dict) -> bool:
    return bool(stored) and all(stored.get(k) == current.get(k) for k in _COMPARED)


def _take_over(project: Project, parent: Project, stage, parent_stored: dict, reasons: list[str]
               ) -> RunResult:
    """The parent's outputs of ``stage`` (same fingerprint) put in place here, with its records."""
    t0 = time.perf_counter()
    tmp_root = new_tmp_root(project, stage)
    try:
        for rel in stage.outputs(project.params):
            carry(parent.root / rel, staged_path(tmp_root, rel))
        swap_into_place(project, stage, tmp_root)
        write_json_atomic(project.fingerprint_path(stage.name), parent_stored)
        try:
            record = json.loads(parent.run_path(stage.name).read_text())
        except (OSError, ValueError):
            record = {}
        write_json_atomic(project.run_path(stage.name), {**record, "carried_from": str(parent.root)})
        project.failure_path(stage.name).unlink(missing_ok=True)
    finally:
        discard(project, stage, tmp_root)
    log.info("%s: taken over from %s (same fingerprint)", stage.name, parent.root)
    return RunResult(stage.name, "carried", reasons, time.perf_counter() - t0)


def run_all(
    project: Project,
    force: bool = False,
    progress: ProgressFactory = log_progress,
    on_stage: Callable[[RunResult], None] | None = None,
    reuse: bool = True,
    parent: Project | None = None,
    only: Collection[str] | None = None,
) -> list[RunResult]:
    """Run every stale stage and everything downstream of it, in dependency order.

    ``only``: run just these stages (the others are neither run nor listed); ``parent``: see
    :func:`run_stage`."""
    results = []
    if force:
        stale = set(project.registry.names())
    else:
        stale = project.registry.downstream({s.name for s in status(project) if s.reasons}, project.params)
    ran: list[str] = []
    for stage in project.registry.ordered(project.params):
        if only is not None and stage.name not in only:
            continue
        if stage.name in stale:
            upstream_ran = [u for u in project.registry.upstream(stage.name, project.params) if u in ran]
            why = [f"upstream reran: {', '.join(upstream_ran)}"] if upstream_ran else []
            result = run_stage(project, stage.name, force=True, progress=progress, why=why, reuse=reuse,
                               parent=parent)
            ran.append(stage.name)
        else:
            result = RunResult(stage.name, "skipped", [])
        results.append(result)
        if on_stage:
            on_stage(result)
    return results
