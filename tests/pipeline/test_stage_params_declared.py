"""Every stage reads only the params it declares (its fingerprint), besides the execution keys.

A param that a stage reads but does not declare can change its output while its cached output
stays "up to date". The real stages run on a smaller smoke profile (one suite, every evaluated
method) with every read of the params recorded (``params_reads``).
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from params_reads import recording

from bcnav_pipeline.config import EXECUTION_KEYS, Params, result_keys
from bcnav_pipeline.config.base import Section
from bcnav_pipeline.pipeline import run_stage
from bcnav_pipeline.project import open_project

REPO = Path(__file__).resolve().parents[2]
STAGES = ("generate_planner_demos", "ingest_human_demos", "segment", "augment", "pretrain", "finetune",
          "evaluate", "report")


@pytest.fixture(scope="module")
def reads_by_stage(tmp_path_factory):
    mp = pytest.MonkeyPatch()
    for name in ("BCNAV_PARAMS", "BCNAV_WORLDS_PATH", "BCNAV_STAGE_MODULES", "BCNAV_STAGE_PLUGINS"):
        mp.delenv(name, raising=False)
    root = tmp_path_factory.mktemp("declared") / "project"
    root.mkdir()
    params = yaml.safe_load((REPO / "params.yaml").read_text())
    params["suites"] = {"simple": {"train_world": "simple_train", "test_world": "simple_test"}}
    (root / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    smoke = yaml.safe_load((REPO / "params/smoke.yaml").read_text())
    smoke["generate"]["episodes_per_suite"] = 2
    smoke["train"]["pretrain"]["epochs"] = smoke["train"]["finetune"]["epochs"] = 1
    smoke["evaluate"]["max_decisions"] = 3
    (root / "smoke.yaml").write_text(yaml.safe_dump(smoke))
    try:
        project = open_project(root=root, extra_params=[root / "smoke.yaml"])
        assert list(project.params.suites) == ["simple"]
        reads = {}
        for name in STAGES:
            with recording(project.params) as stage_reads:
                assert run_stage(project, name).status == "ran"
            reads[name] = stage_reads
        yield project, reads
    finally:
        mp.undo()


@pytest.mark.parametrize("stage", STAGES)
def test_stage_reads_no_param_outside_its_fingerprint(reads_by_stage, stage):
    project, reads = reads_by_stage
    declared = project.registry.get(stage).params
    assert reads[stage].fields, "nothing recorded: the recorder is broken"
    assert reads[stage].outside((*declared, *EXECUTION_KEYS)) == []


def test_recorder_names_a_read_outside_the_declared_keys():
    params = Params()
    with recording(params) as reads:
        assert params.sim.robot.width_m > 0
        params.nav.model_dump()
        params.slice(["features"])
    assert reads.outside(("sim.robot", "features")) == ["nav"]
    assert reads.outside(("sim.robot.length_m", "nav", "features")) == ["sim.robot.width_m"]
    # a section on the way to a declared key is no read of it, a dump of it is
    assert reads.outside(("sim.robot.width_m", "nav.costmap", "features")) == ["nav"]
    with recording(params) as reads:
        params.sim.lidar.model_dump_json()
    assert reads.outside(("sim.lidar.num_beams",)) == ["sim.lidar"]
    assert "__getattribute__" not in vars(Section)


def test_result_keys_cover_every_param_but_the_execution_keys():
    keys = result_keys()
    data = Params().model_dump(mode="json")

    def leaves(node, prefix=""):
        for name, value in node.items():
            key = f"{prefix}{name}"
            if isinstance(value, dict) and value and key != "suites":
                yield from leaves(value, key + ".")
            else:
                yield key

    for leaf in leaves(data):
        executing = any(leaf == k or leaf.startswith(k + ".") for k in EXECUTION_KEYS)
        in_results = any(leaf == k or leaf.startswith(k + ".") for k in keys)
        assert executing != in_results, leaf
