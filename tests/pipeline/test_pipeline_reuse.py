"""Per-unit reuse (``ctx.reuse``): a rerun computes only the units whose fingerprint changed."""

from __future__ import annotations

import json
import os
import shutil

import pytest

from bcnav_pipeline.pipeline import Registry, Stage, StageError, run_stage
from bcnav_pipeline.project import open_project

UNITS_DIR = "stages/squares/units"
COMPUTED: list[int] = []


def unit_dir(k: int) -> str:
    return f"{UNITS_DIR}/unit-{k}"


def run_squares(ctx) -> None:
    """One unit per k < generate.episodes_per_suite: k * k + generate.seed."""
    seed = ctx.params.generate.seed
    shared = ctx.params_slice(exclude=["generate.episodes_per_suite"])
    for k in range(ctx.params.generate.episodes_per_suite):
        if ctx.reuse(f"unit-{k}", {"params": shared}, [unit_dir(k)]):
            continue
        COMPUTED.append(k)
        if os.environ.get("SQUARES_FAIL") == str(k):
            raise RuntimeError(f"unit {k} failed")
        out = ctx.output_path(unit_dir(k))
        out.mkdir()
        (out / "value.json").write_text(json.dumps(k * k + seed))


SQUARES = Stage(
    name="squares",
    run=run_squares,
    params=("generate.seed", "generate.episodes_per_suite"),
    outputs=lambda p: [UNITS_DIR],
)


def project(root, *overrides, stage=SQUARES):
    return open_project(root=root, overrides=list(overrides), registry=Registry([stage]))


def run(root, *overrides, **kwargs):
    COMPUTED.clear()
    result = run_stage(project(root, *overrides), "squares", **kwargs)
    return result, list(COMPUTED)


def values(root) -> dict[str, int]:
    return {p.parent.name: json.loads(p.read_text()) for p in sorted((root / UNITS_DIR).glob("*/value.json"))}


@pytest.fixture
def root(tmp_path, repo_root):
    folder = tmp_path / "project"
    folder.mkdir()
    (folder / "params.yaml").write_text((repo_root / "params.yaml").read_text())
    return folder


def test_more_units_compute_only_the_new_ones(root):
    assert run(root, "generate.episodes_per_suite=2")[1] == [0, 1]
    before = (root / unit_dir(0) / "value.json").stat()
    result, computed = run(root, "generate.episodes_per_suite=3")
    assert result.status == "ran" and computed == [2]
    assert values(root) == {"unit-0": 0, "unit-1": 1, "unit-2": 4}
    assert (root / unit_dir(0) / "value.json").stat().st_ino == before.st_ino  # carried, not rewritten
    info = json.loads((root / "stages/squares/run.json").read_text())
    assert info["units"] == {"reused": ["unit-0", "unit-1"], "computed": ["unit-2"]}
    fingerprint = json.loads((root / "stages/squares/fingerprint.json").read_text())
    assert sorted(fingerprint["units"]) == ["unit-0", "unit-1", "unit-2"]


def test_fewer_units_drop_the_others(root):
    run(root, "generate.episodes_per_suite=3")
    assert run(root, "generate.episodes_per_suite=1")[1] == []
    assert values(root) == {"unit-0": 0}


def test_a_changed_unit_param_recomputes_every_unit(root):
    run(root, "generate.episodes_per_suite=2")
    assert run(root, "generate.episodes_per_suite=2", "generate.seed=5")[1] == [0, 1]
    assert values(root) == {"unit-0": 5, "unit-1": 6}


def test_a_changed_code_version_recomputes_every_unit(root):
    run(root, "generate.episodes_per_suite=2")
    bumped = Stage(name="squares", run=run_squares, params=SQUARES.params, outputs=SQUARES.outputs, version=2)
    COMPUTED.clear()
    run_stage(project(root, "generate.episodes_per_suite=2", stage=bumped), "squares")
    assert COMPUTED == [0, 1]


def test_an_output_changed_on_disk_is_recomputed(root):
    run(root, "generate.episodes_per_suite=2")
    (root / unit_dir(1) / "value.json").write_text("99")
    assert run(root, "generate.episodes_per_suite=3")[1] == [1, 2]
    assert values(root) == {"unit-0": 0, "unit-1": 1, "unit-2": 4}


def test_forced_run_reuses_and_no_reuse_recomputes(root):
    run(root, "generate.episodes_per_suite=2")
    assert run(root, "generate.episodes_per_suite=2", force=True)[1] == []
    assert run(root, "generate.episodes_per_suite=2", force=True, reuse=False)[1] == [0, 1]
    assert values(root) == {"unit-0": 0, "unit-1": 1}


def test_a_failure_after_reusing_units_loses_nothing(root, monkeypatch):
    run(root, "generate.episodes_per_suite=2")
    before = {p: p.read_bytes() for p in (root / "stages/squares").rglob("*") if p.is_file()}
    monkeypatch.setenv("SQUARES_FAIL", "2")
    with pytest.raises(RuntimeError, match="unit 2 failed"):
        run(root, "generate.episodes_per_suite=3")
    after = {p: p.read_bytes() for p in (root / "stages/squares").rglob("*") if p.is_file()}
    assert after.pop(root / "stages/squares/failed.json")
    assert after == before
    monkeypatch.delenv("SQUARES_FAIL")
    assert run(root, "generate.episodes_per_suite=3")[1] == [2]  # the old units are still reusable


def test_a_unit_that_writes_nothing_is_an_error(root):
    def lazy(ctx) -> None:
        ctx.reuse("only", {}, [UNITS_DIR])

    stage = Stage(name="squares", run=lazy, outputs=SQUARES.outputs)
    with pytest.raises(StageError, match="unit 'only' did not write stages/squares/units"):
        run_stage(project(root, stage=stage), "squares")


def test_undeclared_unit_outputs_and_twice_declared_units_are_refused(root):
    def sneaky(ctx) -> None:
        ctx.reuse("a", {}, ["stages/elsewhere"])

    def twice(ctx) -> None:
        ctx.reuse("a", {}, [f"{UNITS_DIR}/a"])
        ctx.reuse("a", {}, [f"{UNITS_DIR}/a"])

    for fn, message in ((sneaky, "writes undeclared output stages/elsewhere"), (twice, "declared twice")):
        stage = Stage(name="squares", run=fn, outputs=SQUARES.outputs)
        with pytest.raises(StageError, match=message):
            run_stage(project(root, stage=stage), "squares")


def test_params_slice_refuses_keys_outside_the_stage_slice(root):
    def wrong(ctx) -> None:
        ctx.params_slice(exclude=["train.seeds"])

    stage = Stage(name="squares", run=wrong, params=("generate.seed",), outputs=SQUARES.outputs)
    with pytest.raises(StageError, match="not in its params slice"):
        run_stage(project(root, stage=stage), "squares")


# -- a parent project (the data-efficiency study's sub-projects) ------------------------------

PLAIN_DIR = "stages/plain/out"


def run_plain(ctx) -> None:
    """One output, no units: generate.seed."""
    COMPUTED.append(-1)
    out = ctx.output_path(PLAIN_DIR)
    out.mkdir()
    (out / "value.json").write_text(json.dumps(ctx.params.generate.seed))


PLAIN = Stage(name="plain", run=run_plain, params=("generate.seed",), outputs=lambda p: [PLAIN_DIR])


def test_a_stage_with_the_parents_fingerprint_takes_its_outputs_over(root, tmp_path):
    parent = project(root, stage=PLAIN)
    run_stage(parent, "plain")
    child_root = tmp_path / "child"
    child_root.mkdir()
    (child_root / "params.yaml").write_text((root / "params.yaml").read_text())
    COMPUTED.clear()
    result = run_stage(project(child_root, stage=PLAIN), "plain", parent=parent)
    assert result.status == "carried" and COMPUTED == []
    assert (child_root / PLAIN_DIR / "value.json").stat().st_ino == (root / PLAIN_DIR / "value.json").stat().st_ino
    assert json.loads((child_root / "stages/plain/fingerprint.json").read_text()) == \
        json.loads((root / "stages/plain/fingerprint.json").read_text())
    assert json.loads((child_root / "stages/plain/run.json").read_text())["carried_from"] == str(root)
    assert run_stage(project(child_root, stage=PLAIN), "plain", parent=parent).status == "skipped"
    # another fingerprint: computed, not taken over
    COMPUTED.clear()
    result = run_stage(project(child_root, "generate.seed=5", stage=PLAIN), "plain", parent=parent)
    assert result.status == "ran" and COMPUTED == [-1]
    assert json.loads((child_root / PLAIN_DIR / "value.json").read_text()) == 5


def test_a_stage_that_runs_reuses_the_parents_units(root, tmp_path):
    parent = project(root, "generate.episodes_per_suite=2")
    run_stage(parent, "squares")
    child_root = tmp_path / "child"
    child_root.mkdir()
    (child_root / "params.yaml").write_text((root / "params.yaml").read_text())
    COMPUTED.clear()
    # one more unit than the parent: the stage's fingerprint differs, units 0 and 1 do not
    result = run_stage(project(child_root, "generate.episodes_per_suite=3"), "squares", parent=parent)
    assert result.status == "ran" and COMPUTED == [2]
    assert values(child_root) == {"unit-0": 0, "unit-1": 1, "unit-2": 4}
    assert (child_root / unit_dir(1) / "value.json").stat().st_ino == (root / unit_dir(1) / "value.json").stat().st_ino
    # a parent unit changed on disk since its run is not reused
    (root / unit_dir(0) / "value.json").unlink()
    (root / unit_dir(0) / "value.json").write_text("99")
    COMPUTED.clear()
    shutil.rmtree(child_root / "stages")
    run_stage(project(child_root, "generate.episodes_per_suite=3"), "squares", parent=parent)
    assert COMPUTED == [0, 2]


OPTIONAL = "extra/optional.json"


def run_optional(ctx) -> None:
    """Copies the optional input, if any."""
    COMPUTED.append(0)
    path = ctx.input_path(OPTIONAL)
    ctx.output_path("stages/opt/out.json").write_text(path.read_text() if path.exists() else "null")


OPT = Stage(name="opt", run=run_optional, outputs=lambda p: ["stages/opt/out.json"],
            optional_inputs=lambda p: [OPTIONAL])


def test_an_optional_input_is_fingerprinted_but_not_required(root):
    from bcnav_pipeline.pipeline.dvc import dvc_stages

    assert run_stage(project(root, stage=OPT), "opt").status == "ran"
    assert (root / "stages/opt/out.json").read_text() == "null"
    assert run_stage(project(root, stage=OPT), "opt").status == "skipped"
    (root / "extra").mkdir()
    (root / OPTIONAL).write_text("[1]")
    assert run_stage(project(root, stage=OPT), "opt").status == "ran"
    assert (root / "stages/opt/out.json").read_text() == "[1]"
    entry = dvc_stages(project(root, stage=OPT))["opt"]
    assert OPTIONAL not in entry.get("deps", [])
    # DVC's run cache must not restore outputs made from another optional input
    assert entry["outs"] == [{"stages/opt/out.json": {"persist": True}}]
