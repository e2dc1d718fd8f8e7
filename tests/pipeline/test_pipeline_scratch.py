"""A stage's scratch folder: keyed by its fingerprint, kept when a run fails, found again by a
rerun with the same fingerprint, emptied for another fingerprint, removed on success."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from bcnav_pipeline.config import Params
from bcnav_pipeline.pipeline import SCRATCH_DIRNAME, Project, Registry, Stage, run_stage

OUT = "stages/scratchy/out.json"


def _run(ctx) -> None:
    scratch = ctx.scratch_dir()
    found = sorted(p.name for p in scratch.iterdir())
    ctx.record("found", found)
    (scratch / f"note-{len(found)}").write_text("done")
    ctx.output_path(OUT).write_text(json.dumps({"seed": ctx.params.generate.seed}))
    if ctx.params.generate.episodes_per_suite == 13:
        raise RuntimeError("killed half-way")


STAGE = Stage(name="scratchy", run=_run, params=("generate",), outputs=lambda p: [OUT])


def _project(root: Path, seed: int, fail: bool) -> Project:
    params = Params()
    params.generate.seed = seed
    params.generate.episodes_per_suite = 13 if fail else 1
    return Project(root=root, params=params, registry=Registry([STAGE]))


def _found(root: Path, record: str = "failed.json") -> list[str]:
    return json.loads((root / "stages/scratchy" / record).read_text())["records"]["found"]


def _scratch_keys(root: Path) -> list[str]:
    base = root / "stages/scratchy" / SCRATCH_DIRNAME
    return sorted(p.name for p in base.iterdir()) if base.is_dir() else []


def test_scratch_outlives_a_failed_run_and_goes_on_success(tmp_path) -> None:
    with pytest.raises(RuntimeError, match="killed half-way"):
        run_stage(_project(tmp_path, seed=1, fail=True), "scratchy")
    first_key = _scratch_keys(tmp_path)
    assert len(first_key) == 1
    with pytest.raises(RuntimeError):
        run_stage(_project(tmp_path, seed=1, fail=True), "scratchy")
    assert _found(tmp_path) == ["note-0"] and _scratch_keys(tmp_path) == first_key

    with pytest.raises(RuntimeError):  # another fingerprint: a fresh folder, the old one gone
        run_stage(_project(tmp_path, seed=2, fail=True), "scratchy")
    assert _found(tmp_path) == [] and len(_scratch_keys(tmp_path)) == 1
    assert _scratch_keys(tmp_path) != first_key

    run_stage(_project(tmp_path, seed=2, fail=False), "scratchy")
    assert _found(tmp_path, "run.json") == []
    assert not (tmp_path / "stages/scratchy" / SCRATCH_DIRNAME).exists()
    assert json.loads((tmp_path / OUT).read_text()) == {"seed": 2}
