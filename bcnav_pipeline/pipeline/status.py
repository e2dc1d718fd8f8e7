"""Whether each stage is up to date, and why not; with the last failure, if any."""

from __future__ import annotations

import dataclasses
from typing import Any

from bcnav_pipeline.pipeline.fingerprint import stage_fingerprint
from bcnav_pipeline.pipeline.project import Project
from bcnav_pipeline.pipeline.stage import Stage

MAX_NAMED_FILES = 3


@dataclasses.dataclass
class StageStatus:
    """A stage's state: ``reasons`` to rerun it (none: up to date) and, when its last run
    failed after its last success, that failure's ``failed_at`` and ``error``."""

    name: str
    reasons: list[str]
    last_failure: dict[str, Any] | None = None

    @property
    def up_to_date(self) -> bool:
        return not self.reasons


def stale_reasons(project: Project, stage: Stage, current: dict[str, Any] | None = None) -> list[str]:
    """Why ``stage`` must run again; empty when it is up to date. ``current`` is its fingerprint
    when the caller has already computed it (hashing inputs is the expensive part)."""
    stored = project.stored_fingerprint(stage.name)
    if stored is None:
        path = project.fingerprint_path(stage.name)
        return [f"{path.name} unreadable"] if path.exists() else ["never run"]
    reasons = []
    current = current or stage_fingerprint(project, stage)
    changed = _changed_keys(current["params"], stored.get("params"))
    if changed:
        reasons.append(f"params changed: {', '.join(changed)}")
    changed_inputs = _changed_keys(current["inputs"], stored.get("inputs"))
    if changed_inputs:
        reasons.append(f"input changed: {', '.join(changed_inputs)}")
    if current["code"] != stored.get("code"):
        files = _changed_keys(current.get("code_files") or {}, stored.get("code_files"))
        if files:
            named = ", ".join(files[:MAX_NAMED_FILES])
            more = f" and {len(files) - MAX_NAMED_FILES} more" if len(files) > MAX_NAMED_FILES else ""
            reasons.append(f"code changed: {named}{more}")
        else:
            reasons.append("code changed")
    missing = [p for p in stage.outputs(project.params) if not (project.root / p).exists()]
    if missing:
        reasons.append(f"output missing: {', '.join(missing)}")
    return reasons


def _changed_keys(current: dict[str, Any], stored: Any) -> list[str]:
    stored = stored if isinstance(stored, dict) else {}
    return sorted(k for k in set(current) | set(stored) if current.get(k) != stored.get(k))


def _failure_summary(project: Project, stage: Stage) -> dict[str, Any] | None:
    failure = project.last_failure(stage.name)
    if failure is None:
        return None
    return {"failed_at": failure.get("failed_at"), "error": failure.get("error")}


def status(project: Project) -> list[StageStatus]:
    """Every stage in order with its staleness reasons, upstream staleness propagated."""
    result: list[StageStatus] = []
    stale: set[str] = set()
    for stage in project.registry.ordered(project.params):
        reasons = stale_reasons(project, stage)
        upstream_stale = [u for u in project.registry.upstream(stage.name, project.params) if u in stale]
        if upstream_stale:
            reasons.append(f"upstream stale: {', '.join(upstream_stale)}")
        if reasons:
            stale.add(stage.name)
        result.append(StageStatus(stage.name, reasons, _failure_summary(project, stage)))
    return result
