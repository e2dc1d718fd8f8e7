"""The stage runner: skipping, rerunning, staleness reasons, atomic outputs, run.json."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bcnav_pipeline.pipeline import (
    TMP_DIRNAME,
    Registry,
    Stage,
    StageError,
    recover_interrupted,
    run_all,
    run_stage,
    status,
)
from bcnav_pipeline.project import open_project
from conftest import fake_registry

NUMBERS = "datasets/fake/numbers.json"
TOTAL = "stages/total/sum.json"


def project(root: Path, *overrides: str):
    return open_project(root=root, overrides=list(overrides), registry=fake_registry())


def reasons(proj) -> dict[str, list[str]]:
    return {s.name: s.reasons for s in status(proj)}


def test_run_all_runs_everything_then_skips(fake_project):
    proj = project(fake_project, "generate.episodes_per_suite=3", "generate.seed=10")
    first = run_all(proj)
    assert [(r.name, r.status) for r in first] == [("numbers", "ran"), ("total", "ran")]
    assert json.loads((fake_project / NUMBERS).read_text()) == [10, 11, 12]
    assert json.loads((fake_project / TOTAL).read_text()) == {"sum": 33}
    second = run_all(project(fake_project, "generate.episodes_per_suite=3", "generate.seed=10"))
    assert [r.status for r in second] == ["skipped", "skipped"]
    assert all(not r for r in reasons(proj).values())


def test_params_change_reruns_stage_and_downstream_only(fake_project):
    run_all(project(fake_project))
    changed = project(fake_project, "generate.seed=5")
    assert reasons(changed)["numbers"] == ["params changed: generate.seed"]
    assert reasons(changed)["total"] == ["upstream stale: numbers"]
    results = run_all(changed)
    assert [r.status for r in results] == ["ran", "ran"]
    assert results[1].reasons == [f"input changed: {NUMBERS}", "upstream reran: numbers"]


def test_downstream_params_change_leaves_upstream_alone(fake_project):
    run_all(project(fake_project))
    changed = project(fake_project, "report.alpha=0.01")
    results = run_all(changed)
    assert [(r.name, r.status) for r in results] == [("numbers", "skipped"), ("total", "ran")]
    assert results[1].reasons == ["params changed: report.alpha"]


def test_input_change_is_detected(fake_project):
    run_all(project(fake_project))
    (fake_project / NUMBERS).write_text("[1, 2]")
    assert reasons(project(fake_project))["total"] == [f"input changed: {NUMBERS}"]
    run_all(project(fake_project))
    assert json.loads((fake_project / TOTAL).read_text()) == {"sum": 3}


def test_code_change_is_detected(fake_project):
    run_all(project(fake_project))
    module = fake_project / "fake_stages.py"
    module.write_text(module.read_text() + "\n# a change\n")
    got = reasons(project(fake_project))
    assert got["numbers"] == ["code changed: fake_stages.py"]
    assert got["total"] == ["code changed: fake_stages.py", "upstream stale: numbers"]


def test_missing_output_is_detected(fake_project):
    run_all(project(fake_project))
    (fake_project / TOTAL).unlink()
    assert reasons(project(fake_project))["total"] == [f"output missing: {TOTAL}"]


def test_an_unreadable_fingerprint_makes_the_stage_stale_and_a_run_repairs_it(fake_project):
    run_all(project(fake_project))
    (fake_project / "stages/numbers/fingerprint.json").write_text("{not json")
    assert reasons(project(fake_project))["numbers"] == ["fingerprint.json unreadable"]
    assert [r.status for r in run_all(project(fake_project))] == ["ran", "ran"]
    assert reasons(project(fake_project))["numbers"] == []


def test_never_run(fake_project):
    assert reasons(project(fake_project)) == {"numbers": ["never run"], "total": ["never run", "upstream stale: numbers"]}


def test_failing_stage_keeps_previous_outputs_and_their_provenance(fake_project, monkeypatch):
    run_all(project(fake_project, "generate.seed=1"))
    before = (fake_project / NUMBERS).read_text()
    records = {name: (fake_project / "stages/numbers" / name).read_bytes()
               for name in ("run.json", "fingerprint.json")}
    monkeypatch.setenv("FAKE_FAIL", "numbers")
    with pytest.raises(RuntimeError, match="failed half-way"):
        run_all(project(fake_project, "generate.seed=2"))
    assert (fake_project / NUMBERS).read_text() == before
    assert not list((fake_project / TMP_DIRNAME).glob("*"))
    for name, data in records.items():  # still the record of the outputs in place
        assert (fake_project / "stages/numbers" / name).read_bytes() == data, name
    failure = json.loads((fake_project / "stages/numbers/failed.json").read_text())
    assert failure["status"] == "failed"
    assert failure["error"] == "RuntimeError: numbers failed half-way"
    assert failure["params"]["generate.seed"] == 2
    assert failure["failed_at"] >= failure["started_at"] and "git_sha" in failure and failure["command"]
    last = {s.name: s.last_failure for s in status(project(fake_project, "generate.seed=2"))}
    assert last["numbers"]["error"] == "RuntimeError: numbers failed half-way"
    assert last["total"] is None
    monkeypatch.delenv("FAKE_FAIL")
    assert reasons(project(fake_project, "generate.seed=2"))["numbers"] == ["params changed: generate.seed"]
    run_all(project(fake_project, "generate.seed=2"))
    assert json.loads((fake_project / NUMBERS).read_text())[0] == 2
    assert not (fake_project / "stages/numbers/failed.json").exists()
    assert json.loads((fake_project / "stages/numbers/run.json").read_text())["params"]["generate.seed"] == 2


def test_sigkill_keeps_previous_outputs_and_reruns(fake_project):
    run_all(project(fake_project, "generate.seed=1"))
    before = (fake_project / NUMBERS).read_text()
    env = {**os.environ, "FAKE_HANG": "numbers"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "bcnav_pipeline.cli", "stage", "run", "numbers", "-S", "generate.seed=9"],
        cwd=fake_project, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )
    deadline = time.monotonic() + 60
    while not list((fake_project / TMP_DIRNAME).rglob("HANGING")):
        assert proc.poll() is None, "the stage exited before it could be killed"
        assert time.monotonic() < deadline
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=30)
    assert (fake_project / NUMBERS).read_text() == before
    proj = project(fake_project, "generate.seed=9")
    assert reasons(proj)["numbers"] == ["params changed: generate.seed"]
    run_all(proj)
    assert json.loads((fake_project / NUMBERS).read_text())[0] == 9
    assert not list((fake_project / TMP_DIRNAME).glob("*"))


def test_interrupted_swap_is_rolled_back(fake_project):
    run_all(project(fake_project))
    before = (fake_project / NUMBERS).read_text()
    proj = project(fake_project)
    stage = proj.registry.get("numbers")
    # Simulate a kill between moving the old output aside and moving the new one in.
    tmp_root = fake_project / TMP_DIRNAME / "numbers-1-dead"
    (tmp_root / "old" / NUMBERS).parent.mkdir(parents=True)
    os.replace(fake_project / NUMBERS, tmp_root / "old" / NUMBERS)
    (tmp_root / "swap.json").write_text(json.dumps({"moved_aside": [NUMBERS]}))
    recover_interrupted(proj, stage)
    assert (fake_project / NUMBERS).read_text() == before
    assert not tmp_root.exists()


def test_run_json_has_provenance(fake_project):
    run_stage(project(fake_project, "generate.seed=4", "generate.episodes_per_suite=2"), "numbers")
    info = json.loads((fake_project / "stages/numbers/run.json").read_text())
    assert info["status"] == "succeeded"
    assert info["params"] == {"generate.seed": 4, "generate.episodes_per_suite": 2}
    assert info["seeds"] == {"generate": 4}
    assert info["records"] == {"count": 2}
    assert info["package_versions"]["python"].startswith("3.")
    assert "numpy" in info["package_versions"]
    assert info["duration_s"] >= 0 and info["started_at"] <= info["ended_at"]
    assert "git_sha" in info
    assert info["platform"]["cpu"]["logical_cores"] >= 1 and isinstance(info["platform"]["cpu"]["flags"], list)
    assert info["platform"]["mode"] in ("x86-64-v3", "native")


def test_force_reruns_an_up_to_date_stage(fake_project):
    proj = project(fake_project)
    run_all(proj)
    assert run_stage(proj, "numbers").status == "skipped"
    forced = run_stage(proj, "numbers", force=True)
    assert (forced.status, forced.reasons) == ("ran", ["forced"])


def test_undeclared_output_is_refused(fake_project):
    def sneaky(ctx):
        ctx.output_path("datasets/other.json").write_text("x")

    proj = open_project(root=fake_project, registry=Registry([Stage(name="sneaky", run=sneaky, outputs=lambda p: ["a"])]))
    with pytest.raises(StageError, match="undeclared output datasets/other.json"):
        run_stage(proj, "sneaky")


def test_declared_output_not_written_fails(fake_project):
    proj = open_project(root=fake_project, registry=Registry([Stage(name="lazy", run=lambda ctx: None, outputs=lambda p: ["x.json"])]))
    with pytest.raises(StageError, match="did not write its declared outputs: x.json"):
        run_stage(proj, "lazy")


def test_order_follows_data_dependencies():
    make = lambda name, ins, outs: Stage(name=name, run=lambda ctx: None, inputs=lambda p: ins, outputs=lambda p: outs)
    registry = Registry([make("b", ["d/a"], ["d/b"]), make("a", [], ["d/a"]), make("c", ["d/b/file"], ["d/c"])])
    from bcnav_pipeline.config import Params

    assert [s.name for s in registry.ordered(Params())] == ["a", "b", "c"]
    assert registry.downstream({"a"}, Params()) == {"a", "b", "c"}


def test_cycle_is_an_error():
    make = lambda name, ins, outs: Stage(name=name, run=lambda ctx: None, inputs=lambda p: ins, outputs=lambda p: outs)
    from bcnav_pipeline.config import Params

    registry = Registry([make("a", ["y"], ["x"]), make("b", ["x"], ["y"])])
    with pytest.raises(ValueError, match="cycle"):
        registry.ordered(Params())
