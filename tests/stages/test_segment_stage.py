"""Stage segment on tiny hand-built raw datasets: files, values, counts, LeRobot loading."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from bcnav_pipeline.config import Params, SegmentParams, SuiteParams
from bcnav_pipeline.constants import (
    ACTION,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_SEMANTIC,
    OBS_STATE,
    WAYPOINT_CLASS,
)
from bcnav_pipeline.data.episode import Episode, EpisodeMetadata
from bcnav_pipeline.data.features import raw_features
from bcnav_pipeline.data.reader import load_lerobot, read_episodes
from bcnav_pipeline.data.stats import check_stats, load_stored_stats
from bcnav_pipeline.data.writer import write_dataset
from bcnav_pipeline.pipeline import Project, Registry, StageInputError, run_stage
from bcnav_pipeline.stages import augment as augment_stage
from bcnav_pipeline.stages import segment as segment_stage

SUITE = "simple"


def _raw_episode(poses: np.ndarray, source: str, classes=None, decision_frames=None,
                 seed: int = 0) -> Episode:
    n = len(poses)
    lidar = np.tile(np.arange(72, dtype=np.float32) / 10, (n, 1)) + np.arange(n)[:, None]
    semantic = np.zeros((n, 72), dtype=np.float32)
    semantic[:, 3] = 1.0
    goal_xy = np.array([10.0, 0.0])
    goal = np.stack([np.arctan2(goal_xy[1] - poses[:, 1], goal_xy[0] - poses[:, 0]) - poses[:, 2],
                     np.hypot(*(goal_xy - poses[:, :2]).T)], axis=1)
    extra = {} if decision_frames is None else {"decision_frames": list(decision_frames)}
    return Episode(
        frames={
            OBS_STATE: poses.astype(np.float32), OBS_LIDAR: lidar, OBS_SEMANTIC: semantic,
            OBS_GOAL: goal.astype(np.float32), ACTION: np.full((n, 2), 0.5, dtype=np.float32),
            WAYPOINT_CLASS: (np.full((n, 1), -1) if classes is None
                             else np.asarray(classes).reshape(-1, 1)).astype(np.int64),
        },
        metadata=EpisodeMetadata("simple_train", "human_1" if source != "planner" else None,
                                 tuple(map(float, poses[0])), (10.0, 0.0), seed, source, extra),
    )


def straight_poses(n: int, step_m: float = 0.1, yaw: float = 0.0) -> np.ndarray:
    d = np.arange(n) * step_m
    return np.stack([1 + d * math.cos(yaw), 1 + d * math.sin(yaw), np.full(n, yaw)], axis=1)


def build_raw_project(root: Path, short_planner_decisions: int = 1, all_phases: bool = True) -> Project:
    """A project with planner_raw (2 episodes) and human_raw (2 episodes) for one suite; the
    second planner episode has ``short_planner_decisions`` decisions."""
    params = Params(suites={SUITE: SuiteParams(train_world="simple_train", test_world="simple_test")},
                    segment=SegmentParams(all_phases=all_phases))
    planner = [
        _raw_episode(straight_poses(30), "planner", [3] * 10 + [5] * 10 + [4] * 10, [0, 10, 20]),
        _raw_episode(straight_poses(12), "planner", [8] * 12,
                     list(range(0, 12, 12 // short_planner_decisions))[:short_planner_decisions],
                     seed=1),
    ]
    # Human 1: 5.0 m straight (two 2 m segments + a 1.0 m tail of 10 frames).
    # Human 2: 2 m along +x, then 2 m along +y with the logged heading still +x, so the second
    # displacement is 90 deg to the left: classes 4 then 8.
    bend = np.concatenate([straight_poses(21), np.stack(
        [np.full(20, 3.0), 1 + np.arange(1, 21) * 0.1, np.zeros(20)], axis=1)])
    human = [_raw_episode(straight_poses(51), "scripted"), _raw_episode(bend, "csv")]
    for name, eps in (("planner_raw", planner), ("human_raw", human)):
        write_dataset(root / "datasets" / SUITE / name, f"test/{name}", 10, raw_features(), eps)
    return Project(root=root, params=params,
                   registry=Registry([segment_stage.STAGE, augment_stage.STAGE]))


@pytest.fixture
def segmented(tmp_path):
    project = build_raw_project(tmp_path)
    run_stage(project, "segment")
    return project


def test_segment_writes_one_frame_per_decision(segmented):
    root = segmented.root / "datasets" / SUITE
    planner = read_episodes(root / "planner_segments")
    assert [ep.num_frames for ep in planner] == [3, 1]
    assert planner[0].frames[ACTION].ravel().tolist() == [3, 5, 4]
    assert planner[0].frames[ACTION].dtype == np.int64
    # Sample k holds the state of the decision frame (lidar row offset = raw frame index).
    assert planner[0].frames[OBS_LIDAR][:, 0].tolist() == [0.0, 10.0, 20.0]
    assert planner[0].metadata.extra["decision_raw_frames"] == [0, 10, 20]
    assert planner[1].metadata.seed == 1 and planner[1].metadata.source == "planner"

    phases = read_episodes(root / "human_segments")
    human = [ep for ep in phases if ep.metadata.extra["segment_phase"] == 0]
    assert [ep.num_frames for ep in human] == [2, 2]
    assert human[0].frames[ACTION].ravel().tolist() == [4, 4]
    assert human[0].metadata.extra["decision_raw_frames"] == [0, 20]
    assert human[0].metadata.extra["tail_frames_dropped"] == 10
    assert human[1].frames[ACTION].ravel().tolist() == [4, 8]
    np.testing.assert_allclose(human[1].frames[OBS_STATE][1], [3.0, 1.0, 0.0], atol=1e-6)
    assert human[1].metadata.source == "csv" and human[1].metadata.task_id == "human_1"
    # Every start frame before the first cut (raw frame 20) is a phase of its own drive.
    of_first = [ep for ep in phases if ep.metadata.extra["raw_episode_index"] == 0]
    assert [ep.metadata.extra["segment_phase"] for ep in of_first] == list(range(20))
    assert all(ep.metadata.extra["decision_raw_frames"][0] == ep.metadata.extra["segment_phase"]
               for ep in of_first)
    assert of_first[5].metadata.extra["decision_raw_frames"] == [5, 25]
    assert "segment_phase" not in planner[0].metadata.extra


def test_all_phases_off_gives_the_papers_segmentation_only(tmp_path):
    project = build_raw_project(tmp_path, all_phases=False)
    run_stage(project, "segment")
    human = read_episodes(tmp_path / "datasets" / SUITE / "human_segments")
    assert [ep.metadata.extra["segment_phase"] for ep in human] == [0, 0]
    assert [ep.frames[ACTION].ravel().tolist() for ep in human] == [[4, 4], [4, 8]]


def test_segment_counts_dropped_tails_in_run_json(segmented):
    run = json.loads((segmented.root / "stages" / "segment" / "run.json").read_text())
    rec = run["records"]
    assert rec["simple.human.decisions"] == 4
    assert rec["simple.human.samples"] > 4 * 10  # every phase's decisions
    # Human 1 drops its 1.0 m tail (10 frames); the bend ends exactly on a segment boundary.
    assert rec["simple.human.tails_dropped"] == 1
    assert rec["simple.human.tail_frames_dropped"] == 10
    assert rec["simple.human.episodes_without_decision"] == 0
    assert rec["simple.planner.decisions"] == 4 and rec["simple.planner.tails_dropped"] == 0


@pytest.mark.parametrize("name", ["planner_segments", "human_segments"])
def test_segments_load_offline_with_lerobot_and_stats_match(segmented, name):
    root = segmented.root / "datasets" / SUITE / name
    ds = load_lerobot(root)
    episodes = read_episodes(root)
    assert ds.num_frames == sum(ep.num_frames for ep in episodes)
    item = ds[0]
    assert tuple(item[OBS_LIDAR].shape) == (72,)
    assert check_stats(root) == []
    stored = load_stored_stats(root)
    lidar = np.concatenate([ep.frames[OBS_LIDAR] for ep in episodes])
    np.testing.assert_allclose(stored[OBS_LIDAR]["mean"], lidar.mean(axis=0), rtol=1e-5)
    np.testing.assert_allclose(stored[OBS_LIDAR]["max"], lidar.max(axis=0))
    actions = np.concatenate([ep.frames[ACTION] for ep in episodes]).astype(float)
    np.testing.assert_allclose(stored[ACTION]["mean"], actions.mean(axis=0), rtol=1e-6)


def test_planner_episode_without_decision_frames_fails_with_file(tmp_path):
    project = build_raw_project(tmp_path)
    bad = tmp_path / "datasets" / SUITE / "planner_raw"
    import shutil
    shutil.rmtree(bad)
    write_dataset(bad, "test/p", 10, raw_features(),
                  [_raw_episode(straight_poses(5), "planner", [4] * 5, None)])
    with pytest.raises(StageInputError, match=r"planner_raw: episode 0: metadata.extra has no "
                                              r"'decision_frames'"):
        run_stage(project, "segment")
    assert not (tmp_path / "datasets" / SUITE / "planner_segments").exists()


def test_new_human_data_recompute_only_the_human_units(tmp_path):
    """segment and augment: each (suite, kind) dataset is a unit; changed human recordings
    leave the planner datasets carried over (same files), the human ones recomputed."""
    project = build_raw_project(tmp_path)
    run_stage(project, "segment")
    run_stage(project, "augment")
    data = tmp_path / "datasets" / SUITE
    inodes = {name: {p.relative_to(data / name): p.stat().st_ino for p in (data / name).rglob("*") if p.is_file()}
              for name in ("planner_segments", "planner_train", "human_train")}
    shutil.rmtree(data / "human_raw")
    write_dataset(data / "human_raw", "test/human_raw", 10, raw_features(),
                  [_raw_episode(straight_poses(51), "scripted")])
    for stage in ("segment", "augment"):
        assert run_stage(project, stage).status == "ran"
        units = json.loads((tmp_path / "stages" / stage / "run.json").read_text())["units"]
        assert units == {"reused": [f"{SUITE}/planner"], "computed": [f"{SUITE}/human"]}
    for name in ("planner_segments", "planner_train"):
        assert {p.relative_to(data / name): p.stat().st_ino for p in (data / name).rglob("*")
                if p.is_file()} == inodes[name]
    human_train = read_episodes(data / "human_train")
    assert {ep.metadata.extra["raw_episode_index"] for ep in human_train} == {0}
