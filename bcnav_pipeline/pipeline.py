"""The stage runner: a registry of stages, fingerprints, atomic outputs and run-all.

A stage declares its params slice, its inputs and outputs (paths relative to the project root)
and the code it depends on. Its fingerprint is a hash of the params slice, the content of its
inputs and the source of that code. ``run_all`` skips stages whose stored fingerprint matches
and reruns exactly the stale ones and everything downstream of them.

A stage writes into a temporary folder (``ctx.output_path``); only when it returns are its
outputs renamed into place, so a stage that raises or is killed leaves the previous outputs as
they were. Each run writes ``stages/<stage>/run.json``.
"""

from __future__ import annotations

import contextlib
import dataclasses
import datetime as dt
import fcntl
import hashlib
import importlib
import importlib.metadata
import importlib.util
import json
import logging
import os
import platform
import shutil
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, Protocol

from bcnav_pipeline import portability
from bcnav_pipeline.config import Params

log = logging.getLogger(__name__)

TMP_DIRNAME = ".bcnav-tmp"
STAGES_DIRNAME = "stages"
FINGERPRINT_FILE = "fingerprint.json"
RUN_FILE = "run.json"
PLUGINS_ENV = "BCNAV_STAGE_PLUGINS"
MODULES_ENV = "BCNAV_STAGE_MODULES"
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
)


class StageInputError(Exception):
    """Bad input to a stage (a corrupt file, a missing field): the CLI exits 2 with the message."""


class StageError(Exception):
    """A stage failed for a reason inside the pipeline (the CLI exits 1)."""


class UnknownStageError(KeyError):
    """A stage name that is not registered."""

    def __str__(self) -> str:
        return str(self.args[0])


PathsFn = Callable[[Params], list[str]]


@dataclasses.dataclass(frozen=True)
class Stage:
    """One step of the pipeline. ``run`` is a thin wrapper over library code."""

    name: str
    run: Callable[["StageContext"], None]
    params: tuple[str, ...] = ()
    inputs: PathsFn = lambda params: []
    outputs: PathsFn = lambda params: []
    code: tuple[str, ...] = ()
    metrics: tuple[str, ...] = ()
    description: str = ""
    version: int = 1

    @property
    def module(self) -> str:
        return self.run.__module__

    def summary(self) -> str:
        """The description, else the first line of ``run``'s docstring."""
        doc_lines = (self.run.__doc__ or "").strip().splitlines()
        return self.description or (doc_lines[0] if doc_lines else "")


class Registry:
    """Stages in declaration order; :meth:`ordered` sorts them by data dependencies."""

    def __init__(self, stages: list[Stage] | None = None) -> None:
        self._stages: dict[str, Stage] = {}
        for stage in stages or []:
            self.register(stage)

    def register(self, stage: Stage) -> Stage:
        if stage.name in self._stages:
            raise ValueError(f"stage {stage.name!r} is registered twice")
        if stage.name == "all":
            raise ValueError("'all' is reserved")
        self._stages[stage.name] = stage
        return stage

    def names(self) -> list[str]:
        return list(self._stages)

    def get(self, name: str) -> Stage:
        if name not in self._stages:
            known = ", ".join(self._stages) or "none"
            raise UnknownStageError(f"unknown stage {name!r}; registered stages: {known}")
        return self._stages[name]

    def producers(self, params: Params) -> dict[str, str]:
        """Output path -> name of the stage that writes it."""
        out: dict[str, str] = {}
        for stage in self._stages.values():
            for path in stage.outputs(params):
                if path in out:
                    raise ValueError(f"{path} is an output of both {out[path]} and {stage.name}")
                out[path] = stage.name
        return out

    def upstream(self, name: str, params: Params) -> list[str]:
        producers = self.producers(params)
        stage = self.get(name)
        found = []
        for path in stage.inputs(params):
            for out_path, producer in producers.items():
                if producer != name and _path_covers(out_path, path) and producer not in found:
                    found.append(producer)
        return found

    def ordered(self, params: Params) -> list[Stage]:
        """Topological order over inputs/outputs, ties broken by declaration order."""
        deps = {name: set(self.upstream(name, params)) for name in self._stages}
        order: list[str] = []
        remaining = list(self._stages)
        while remaining:
            ready = [n for n in remaining if deps[n] <= set(order)]
            if not ready:
                raise ValueError(f"stages form a cycle: {', '.join(remaining)}")
            order.append(ready[0])
            remaining.remove(ready[0])
        return [self._stages[n] for n in order]

    def downstream(self, names: set[str], params: Params) -> set[str]:
        """``names`` and every stage that (transitively) reads what they write."""
        closure = set(names)
        for stage in self.ordered(params):
            if set(self.upstream(stage.name, params)) & closure:
                closure.add(stage.name)
        return closure


def _path_covers(output: str, input_path: str) -> bool:
    out, inp = Path(output), Path(input_path)
    return out == inp or out in inp.parents or inp in out.parents


def default_registry() -> Registry:
    """The built-in stages (``bcnav_pipeline.stages.STAGE_MODULES``) plus plugins.

    ``BCNAV_STAGE_PLUGINS`` names extra modules (comma-separated), appended after the built-in
    stages; ``BCNAV_STAGE_MODULES`` replaces the built-in list altogether (tests use it). Each
    module defines ``STAGE`` or ``STAGES``.
    """
    from bcnav_pipeline import stages as stages_pkg

    def _names(env: str) -> list[str]:
        return [m.strip() for m in os.environ.get(env, "").split(",") if m.strip()]

    registry = Registry()
    if os.environ.get(MODULES_ENV) is not None:
        modules = _names(MODULES_ENV)
    else:
        modules = [f"bcnav_pipeline.stages.{m}" for m in stages_pkg.STAGE_MODULES]
    modules += _names(PLUGINS_ENV)
    for module_name in modules:
        module = importlib.import_module(module_name)
        found = getattr(module, "STAGES", None) or [getattr(module, "STAGE", None)]
        if not found or found[0] is None:
            raise StageError(f"stage module {module_name} defines neither STAGE nor STAGES")
        for stage in found:
            registry.register(stage)
    return registry


# ---------------------------------------------------------------------------------------------
# Hashing
# ---------------------------------------------------------------------------------------------


def _hash_bytes(data: bytes) -> str:
    return hashlib.blake2b(data, digest_size=16).hexdigest()


def hash_path(path: Path, exclude_names: tuple[str, ...] = ("__pycache__",)) -> str | None:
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


def code_paths(stage: Stage) -> list[Path]:
    """Source files or package folders whose content is the stage's code version."""
    paths = []
    for module_name in (stage.module, *stage.code):
        spec = importlib.util.find_spec(module_name)
        if spec is None or spec.origin is None:
            raise StageError(f"stage {stage.name}: code module {module_name} not found")
        origin = Path(spec.origin)
        paths.append(origin.parent if spec.submodule_search_locations else origin)
    return paths


def code_version(stage: Stage) -> str:
    parts = [f"version={stage.version}"]
    for path in code_paths(stage):
        parts.append(f"{path.name}:{hash_path(path)}")
    return _hash_bytes("|".join(parts).encode())


# ---------------------------------------------------------------------------------------------
# Project, fingerprints, status
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass
class Project:
    """A project root with its validated params and its stage registry."""

    root: Path
    params: Params
    registry: Registry
    params_files: tuple[Path, ...] = ()

    def stage_dir(self, name: str) -> Path:
        return self.root / STAGES_DIRNAME / name

    def fingerprint(self, stage: Stage) -> dict[str, Any]:
        return {
            "params": self.params.slice(stage.params),
            "inputs": {p: hash_path(self.root / p) for p in stage.inputs(self.params)},
            "code": code_version(stage),
        }

    def stored_fingerprint(self, stage: Stage) -> dict[str, Any] | None:
        path = self.stage_dir(stage.name) / FINGERPRINT_FILE
        try:
            return json.loads(path.read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            return None


@dataclasses.dataclass
class StageStatus:
    name: str
    reasons: list[str]

    @property
    def up_to_date(self) -> bool:
        return not self.reasons


def stale_reasons(project: Project, stage: Stage, current: dict[str, Any] | None = None) -> list[str]:
    """Why ``stage`` must run again; empty when it is up to date. ``current`` is its fingerprint
    when the caller has already computed it (hashing inputs is the expensive part)."""
    stored = project.stored_fingerprint(stage)
    if stored is None:
        return ["never run"]
    reasons = []
    current = current or project.fingerprint(stage)
    changed = sorted(
        key
        for key in set(current["params"]) | set(stored.get("params", {}))
        if current["params"].get(key) != stored.get("params", {}).get(key)
    )
    if changed:
        reasons.append(f"params changed: {', '.join(changed)}")
    changed_inputs = sorted(
        p
        for p in set(current["inputs"]) | set(stored.get("inputs", {}))
        if current["inputs"].get(p) != stored.get("inputs", {}).get(p)
    )
    if changed_inputs:
        reasons.append(f"input changed: {', '.join(changed_inputs)}")
    if current["code"] != stored.get("code"):
        reasons.append("code changed")
    missing = [p for p in stage.outputs(project.params) if not (project.root / p).exists()]
    if missing:
        reasons.append(f"output missing: {', '.join(missing)}")
    return reasons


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
        result.append(StageStatus(stage.name, reasons))
    return result


# ---------------------------------------------------------------------------------------------
# Progress and context
# ---------------------------------------------------------------------------------------------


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
    """What a stage sees: params, where its inputs are, where to write its outputs."""

    def __init__(
        self,
        project: Project,
        stage: Stage,
        tmp_root: Path,
        progress: ProgressFactory = log_progress,
    ) -> None:
        self.project = project
        self.stage = stage
        self.params = project.params
        self.root = project.root
        self.tmp_root = tmp_root
        self.records: dict[str, Any] = {}
        self.seeds: dict[str, Any] = {}
        self._progress = progress
        self._inputs = set(stage.inputs(project.params))
        self._outputs = list(stage.outputs(project.params))

    @property
    def workers(self) -> int:
        return max(1, os.cpu_count() or 1)

    def input_path(self, rel: str) -> Path:
        """The location of a declared input (reading undeclared paths would break caching)."""
        if not any(_path_covers(p, rel) for p in self._inputs):
            raise StageError(f"stage {self.stage.name} reads undeclared input {rel}")
        return self.root / rel

    def output_path(self, rel: str) -> Path:
        """A fresh temporary location for a declared output; its parent folder exists."""
        if not any(Path(p) == Path(rel) or Path(p) in Path(rel).parents for p in self._outputs):
            raise StageError(f"stage {self.stage.name} writes undeclared output {rel}")
        path = self.tmp_root / "new" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    def record(self, key: str, value: Any) -> None:
        self.records[key] = value

    def record_seed(self, key: str, value: Any) -> None:
        self.seeds[key] = value

    def progress(self, description: str, total: int | None = None) -> contextlib.AbstractContextManager[ProgressBar]:
        return self._progress(description, total)


# ---------------------------------------------------------------------------------------------
# Running
# ---------------------------------------------------------------------------------------------


@dataclasses.dataclass
class RunResult:
    name: str
    status: str  # "ran", "skipped", "failed"
    reasons: list[str]
    duration_s: float = 0.0
    error: str | None = None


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


def _write_json_atomic(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex}.tmp")
    tmp.write_text(json.dumps(data, indent=2, sort_keys=False, default=str) + "\n")
    os.replace(tmp, path)


def _journal_path(tmp_root: Path) -> Path:
    return tmp_root / "swap.json"


def recover_interrupted(project: Project, stage: Stage) -> None:
    """Undo the leftovers of a run that was killed: restore outputs moved aside mid-swap and
    delete the temporary folders of dead runs."""
    tmp_base = project.root / TMP_DIRNAME
    if not tmp_base.is_dir():
        return
    for tmp_root in sorted(tmp_base.glob(f"{stage.name}-*")):
        journal = _journal_path(tmp_root)
        if journal.exists():
            for rel in json.loads(journal.read_text()).get("moved_aside", []):
                old = tmp_root / "old" / rel
                dest = project.root / rel
                if old.exists() and not dest.exists():
                    dest.parent.mkdir(parents=True, exist_ok=True)
                    os.replace(old, dest)
                    log.warning("restored %s from an interrupted run of %s", rel, stage.name)
        shutil.rmtree(tmp_root, ignore_errors=True)


def _swap_into_place(project: Project, stage: Stage, tmp_root: Path) -> None:
    outputs = stage.outputs(project.params)
    missing = [rel for rel in outputs if not (tmp_root / "new" / rel).exists()]
    if missing:
        raise StageError(f"stage {stage.name} did not write its declared outputs: {', '.join(missing)}")
    moved: list[str] = []
    journal = _journal_path(tmp_root)
    for rel in outputs:
        dest = project.root / rel
        if dest.exists() or dest.is_symlink():
            old = tmp_root / "old" / rel
            old.parent.mkdir(parents=True, exist_ok=True)
            moved.append(rel)
            _write_json_atomic(journal, {"moved_aside": moved})
            os.replace(dest, old)
        dest.parent.mkdir(parents=True, exist_ok=True)
        os.replace(tmp_root / "new" / rel, dest)
    journal.unlink(missing_ok=True)


@contextlib.contextmanager
def _stage_lock(project: Project, stage: Stage) -> Iterator[None]:
    lock_path = project.stage_dir(stage.name) / ".lock"
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with lock_path.open("w") as handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError as exc:
            raise StageError(f"stage {stage.name} is already running in {project.root}") from exc
        yield


def run_stage(
    project: Project,
    name: str,
    force: bool = False,
    progress: ProgressFactory = log_progress,
    why: list[str] | None = None,
) -> RunResult:
    """Run one stage if it is stale (or ``force``); outputs land atomically.

    ``why`` adds reasons decided by the caller (e.g. an upstream stage reran)."""
    stage = project.registry.get(name)
    with _stage_lock(project, stage):
        recover_interrupted(project, stage)
        fingerprint = project.fingerprint(stage)
        reasons = stale_reasons(project, stage, fingerprint) + list(why or [])
        if not reasons and not force:
            log.info("%s: up to date, skipped", name)
            return RunResult(name, "skipped", [])
        if force and not reasons:
            reasons = ["forced"]
        missing_inputs = [p for p in stage.inputs(project.params) if not (project.root / p).exists()]
        if missing_inputs:
            producers = project.registry.producers(project.params)
            upstream = sorted({producers[o] for o in producers for p in missing_inputs if _path_covers(o, p)})
            hint = f"; run {', '.join(upstream)} first" if upstream else "; no stage writes it, so it must be provided"
            raise StageInputError(f"stage {name}: missing input(s) {', '.join(missing_inputs)}{hint}")
        tmp_root = project.root / TMP_DIRNAME / f"{name}-{os.getpid()}-{uuid.uuid4().hex[:8]}"
        tmp_root.mkdir(parents=True)
        ctx = StageContext(project, stage, tmp_root, progress)
        started = dt.datetime.now(dt.timezone.utc)
        t0 = time.perf_counter()
        log.info("%s: running (%s)", name, "; ".join(reasons))
        error: BaseException | None = None
        try:
            stage.run(ctx)
            _swap_into_place(project, stage, tmp_root)
            _write_json_atomic(project.stage_dir(name) / FINGERPRINT_FILE, fingerprint)
        except BaseException as exc:  # noqa: BLE001 - recorded, then re-raised
            error = exc
        finally:
            duration_s = time.perf_counter() - t0
            run_info = {
                "stage": name,
                "status": "failed" if error else "succeeded",
                "reasons": reasons,
                "error": f"{type(error).__name__}: {error}" if error else None,
                "git_sha": git_sha(project.root),
                "git_dirty": git_dirty(project.root),
                "params_files": [str(p) for p in project.params_files],
                "params": fingerprint["params"],
                "seeds": ctx.seeds,
                "records": ctx.records,
                "inputs": fingerprint["inputs"],
                "outputs": stage.outputs(project.params),
                "code_version": fingerprint["code"],
                "package_versions": package_versions(),
                "platform": portability.describe(),
                "started_at": started.isoformat(),
                "ended_at": dt.datetime.now(dt.timezone.utc).isoformat(),
                "duration_s": round(duration_s, 3),
                "command": sys.argv,
            }
            _write_json_atomic(project.stage_dir(name) / RUN_FILE, run_info)
            if error is not None and _journal_path(tmp_root).exists():
                recover_interrupted(project, stage)
            shutil.rmtree(tmp_root, ignore_errors=True)
        if error is not None:
            log.error("%s: failed after %.1f s: %s", name, duration_s, error)
            raise error
        log.info("%s: done in %.1f s", name, duration_s)
        return RunResult(name, "ran", reasons, duration_s)


def run_all(
    project: Project,
    force: bool = False,
    progress: ProgressFactory = log_progress,
    on_stage: Callable[[RunResult], None] | None = None,
) -> list[RunResult]:
    """Run every stale stage and everything downstream of it, in dependency order."""
    results = []
    if force:
        stale = set(project.registry.names())
    else:
        stale = project.registry.downstream({s.name for s in status(project) if s.reasons}, project.params)
    ran: list[str] = []
    for stage in project.registry.ordered(project.params):
        if stage.name in stale:
            upstream_ran = [u for u in project.registry.upstream(stage.name, project.params) if u in ran]
            why = [f"upstream reran: {', '.join(upstream_ran)}"] if upstream_ran else []
            result = run_stage(project, stage.name, force=True, progress=progress, why=why)
            ran.append(stage.name)
        else:
            result = RunResult(stage.name, "skipped", [])
        results.append(result)
        if on_stage:
            on_stage(result)
    return results
