"""Stage ingest_human_demos: scripted stand-in and real recordings into human_raw /
human_eval_raw; bad recordings fail the stage naming the file and the reason."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest

pytest.importorskip("pybullet")

from bcnav_pipeline.config import Params, SuiteParams
from bcnav_pipeline.constants import ACTION, OBS_LIDAR, OBS_SEMANTIC, OBS_STATE, WAYPOINT_CLASS
from bcnav_pipeline.data.reader import load_lerobot, read_episodes, read_provenance
from bcnav_pipeline.data.stats import check_stats, load_stored_stats
from bcnav_pipeline.demos.jobs import ScriptJob, run_script_job
from bcnav_pipeline.demos.pose_log import write_pose_log
from bcnav_pipeline.pipeline import Project, Registry, StageInputError, run_stage
from bcnav_pipeline.stages import ingest_human_demos
from bcnav_pipeline.worlds.loader import load_world


def _params(**ingest) -> Params:
    params = Params(suites={"simple": SuiteParams(train_world="simple_train",
                                                  test_world="simple_test")})
    params.ingest.demos_per_task = 1
    params.ingest.eval_demos_per_task = 1
    params.ingest.workers = 1
    for key, value in ingest.items():
        setattr(params.ingest, key, value)
    return params


def _project(root, params) -> Project:
    return Project(root=root, params=params, registry=Registry([ingest_human_demos.STAGE]))


@pytest.fixture(scope="module")
def scripted(tmp_path_factory):
    root = tmp_path_factory.mktemp("ingest_scripted")
    project = _project(root, _params())
    run_stage(project, "ingest_human_demos")
    return project


def test_scripted_source_writes_human_and_eval_datasets(scripted):
    root = scripted.root
    human = read_episodes(root / "datasets/simple/human_raw")
    evals = read_episodes(root / "datasets/simple/human_eval_raw")
    assert sorted(ep.metadata.task_id for ep in human) == ["human_1", "human_2", "human_3"]
    assert {ep.metadata.world for ep in human} == {"simple_train"}
    assert sorted((ep.metadata.world, ep.metadata.task_id) for ep in evals) == [
        (w, f"eval_{i}") for w in ("simple_test", "simple_train") for i in (1, 2, 3)]
    world = load_world("simple_train")
    for ep in human:
        meta = ep.metadata
        assert meta.source == "scripted" and isinstance(meta.seed, int)
        task = world.tasks[meta.task_id]
        assert meta.goal == pytest.approx(task.goal_xy_m)
        np.testing.assert_allclose(meta.start[:2], task.start_xy_m, atol=1e-6)
        assert meta.extra["task_kind"] == "human" and meta.extra["lidar"] == "simulated"
        state = ep.frames[OBS_STATE]
        assert ep.frames[OBS_LIDAR].shape == (len(state), 72)
        assert ep.frames[OBS_SEMANTIC].max() == 1.0  # the target objects are seen
        assert (ep.frames[WAYPOINT_CLASS] == -1).all()
        assert np.hypot(*np.diff(state[:, :2], axis=0).T).max() < 0.15  # 10 Hz, <= 1 m/s
        assert ep.frames[ACTION][:, 0].max() > 0.4
    run = json.loads((root / "stages/ingest_human_demos/run.json").read_text())
    assert run["records"]["simple.human_raw.episodes"] == 3
    assert run["records"]["simple.human_eval_raw.episodes"] == 6


def test_scripted_recordings_are_kept_in_the_raw_layout(scripted):
    folder = scripted.root / "stages/ingest_human_demos/recordings/simple"
    files = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*.csv"))
    assert len(files) == 9 and "simple_train/human_1/demo_00.csv" in files
    table = pd.read_csv(folder / "simple_train/human_1/demo_00.csv")
    assert list(table.columns) == ["t", "x", "y", "yaw", "v", "omega"]


@pytest.mark.parametrize("name", ["human_raw", "human_eval_raw"])
def test_ingested_datasets_load_offline_and_stats_match(scripted, name):
    root = scripted.root / "datasets/simple" / name
    ds = load_lerobot(root)
    assert ds.fps == 10 and ds.num_episodes == (3 if name == "human_raw" else 6)
    assert check_stats(root) == []
    state = np.concatenate([ep.frames[OBS_STATE] for ep in read_episodes(root)])
    stored = load_stored_stats(root)
    np.testing.assert_allclose(stored[OBS_STATE]["mean"], state.mean(axis=0), rtol=1e-5)
    np.testing.assert_allclose(stored[OBS_STATE]["min"], state.min(axis=0))


def _raw_folder(root, params):
    """datasets/raw/simple with one CSV per human task and one Parquet eval log."""
    raw = root / "datasets/raw/simple"
    for task_id in ("human_1", "human_2"):
        rec = run_script_job(ScriptJob("simple_train", task_id, 0, 5), params)
        write_pose_log(rec, raw / "simple_train" / task_id / "run1.csv")
    rec = run_script_job(ScriptJob("simple_test", "eval_1", 0, 5), params)
    write_pose_log(rec.with_(v_mps=None, omega_radps=None),
                   raw / "simple_test" / "eval_1" / "ref.parquet")
    return raw


def _add_ros2_bag(raw):
    """A ROS 2 bag (odometry 0.8 m/s along +x from (1, 1), /cmd_vel, /scan) for human_3."""
    from recording_factories import write_bag

    (raw / "simple_train" / "human_3").mkdir(parents=True)
    write_bag(raw / "simple_train" / "human_3" / "bag1", ros1=False)


def test_recordings_source_reads_the_raw_layout(tmp_path):
    params = _params(source="recordings")
    raw = _raw_folder(tmp_path, params)
    _add_ros2_bag(raw)
    run_stage(_project(tmp_path, params), "ingest_human_demos")
    human = read_episodes(tmp_path / "datasets/simple/human_raw")
    assert [(e.metadata.task_id, e.metadata.source, e.metadata.seed) for e in human] == [
        ("human_1", "csv", None), ("human_2", "csv", None), ("human_3", "rosbag", None)]
    bag = human[2]
    assert bag.metadata.extra["lidar"] == "recorded"
    assert bag.num_frames == 31  # 3.0 s resampled at 10 Hz
    # Scans every 0.5 s with ranges 2.0 + k/10, held until the next scan.
    np.testing.assert_allclose(bag.frames[OBS_LIDAR][[0, 4, 5, 30], 0], [2.0, 2.0, 2.5, 5.0])
    np.testing.assert_allclose(bag.frames[ACTION][:-1], [[0.8, 0.1]] * 30, atol=1e-6)
    assert human[0].metadata.extra["recording"] == "datasets/raw/simple/simple_train/human_1/run1.csv"
    evals = read_episodes(tmp_path / "datasets/simple/human_eval_raw")
    assert [(e.metadata.world, e.metadata.task_id) for e in evals] == [("simple_test", "eval_1")]
    assert evals[0].frames[ACTION][:-1, 0].max() > 0.3  # v derived from the poses
    assert not (tmp_path / "stages/ingest_human_demos/recordings").exists()
    assert raw.is_dir()


def test_a_bad_recording_fails_the_stage_with_file_and_reason(tmp_path):
    params = _params(source="recordings")
    raw = _raw_folder(tmp_path, params)
    bad = raw / "simple_train/human_2/run1.csv"
    table = pd.read_csv(bad)
    table.loc[30:, "x"] += 2.0
    table.to_csv(bad, index=False)
    with pytest.raises(StageInputError, match=r"simple_train/human_2/run1\.csv: teleport jump of "
                                              r"\d\.\d+ m between samples 29 and 30"):
        run_stage(_project(tmp_path, params), "ingest_human_demos")
    assert not (tmp_path / "datasets/simple/human_raw").exists()
    assert not (tmp_path / "datasets/simple/human_eval_raw").exists()


def test_recording_of_a_world_outside_the_suite_is_rejected(tmp_path):
    params = _params(source="recordings")
    raw = _raw_folder(tmp_path, params)
    (raw / "urban_train" / "human_1").mkdir(parents=True)
    (raw / "simple_train/human_1/run1.csv").rename(raw / "urban_train/human_1/x.csv")
    with pytest.raises(StageInputError, match=r"x\.csv: world 'urban_train' is not part of suite "
                                              r"'simple'"):
        run_stage(_project(tmp_path, params), "ingest_human_demos")


def test_missing_raw_folder_is_an_input_error(tmp_path):
    with pytest.raises(StageInputError, match="missing input"):
        run_stage(_project(tmp_path, _params(source="recordings")), "ingest_human_demos")


def test_ingested_datasets_record_stage_provenance(scripted):
    sliced = scripted.params.slice(ingest_human_demos.STAGE.params)
    for name, other_count in (("human_raw", "eval_demos_per_task"),
                              ("human_eval_raw", "demos_per_task")):
        made_by = read_provenance(scripted.root / "datasets/simple" / name)["provenance"]
        assert made_by["stage"] == ingest_human_demos.NAME
        expected = {**sliced, "ingest": {k: v for k, v in sliced["ingest"].items() if k != other_count}}
        assert made_by["params"] == expected
        assert "git_sha" not in made_by and made_by["suite"] == "simple" and made_by["source"] == "scripted"


def test_a_new_demo_count_reruns_the_fine_tuning_demos_only(tmp_path):
    project = _project(tmp_path, _params())
    run_stage(project, "ingest_human_demos")
    eval_dataset = tmp_path / "datasets/simple/human_eval_raw"
    before = {p.relative_to(tmp_path): p.read_bytes() for p in eval_dataset.rglob("*") if p.is_file()}
    project = _project(tmp_path, _params(demos_per_task=2))
    result = run_stage(project, "ingest_human_demos")
    assert result.status == "ran"
    run = json.loads((tmp_path / "stages/ingest_human_demos/run.json").read_text())
    assert run["units"] == {"reused": ["simple/eval"], "computed": ["simple/human"]}
    assert run["records"]["simple.human_raw.episodes"] == 6
    assert "simple.human_eval_raw.episodes" not in run["records"]
    after = {p.relative_to(tmp_path): p.read_bytes() for p in eval_dataset.rglob("*") if p.is_file()}
    assert after == before
    folder = tmp_path / "stages/ingest_human_demos/recordings/simple"
    assert len(list(folder.rglob("*.csv"))) == 6 + 6  # 2 per human task, the 6 references kept
    assert len(read_episodes(tmp_path / "datasets/simple/human_raw")) == 6
