"""Stage augment on tiny segmented datasets: layout, stacking, frame types, LeRobot loading."""

from __future__ import annotations

import numpy as np
import pytest
from test_segment_stage import SUITE, build_raw_project


def test_episode_level_docstring_example_holds():
    import doctest

    import bcnav_pipeline.transforms.episodes as episodes_module

    result = doctest.testmod(episodes_module)
    assert result.attempted > 0 and result.failed == 0

from bcnav_pipeline.constants import (
    ACTION,
    FRAME_TYPE,
    FRAME_TYPES,
    OBS_BEARING_STACK,
    OBS_DISTANCE_STACK,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_LIDAR_STACK,
    OBS_SEMANTIC_STACK,
    OBS_STATE,
)
from bcnav_pipeline.data.reader import load_lerobot, read_episodes, read_provenance
from bcnav_pipeline.data.stats import check_stats, load_stored_stats
from bcnav_pipeline.pipeline import run_stage


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    project = build_raw_project(tmp_path_factory.mktemp("augment"))
    run_stage(project, "segment")
    run_stage(project, "augment")
    return project


def test_train_episodes_have_three_frames_per_decision(trained):
    root = trained.root / "datasets" / SUITE
    seg = read_episodes(root / "planner_segments")
    train = read_episodes(root / "planner_train")
    assert [ep.num_frames for ep in train] == [9, 3]
    ep, src = train[0], seg[0]
    assert [FRAME_TYPES[i] for i in ep.frames[FRAME_TYPE].ravel()[:3]] == list(FRAME_TYPES[:3])
    # Planner classes 3, 5, 4 -> corrective +45: c-2, -45: c+2.
    assert ep.frames[ACTION].ravel().tolist() == [3, 1, 5, 5, 3, 7, 4, 2, 6]
    lidar = ep.frames[OBS_LIDAR_STACK]
    assert lidar.shape == (9, 2, 72)
    # Main frame of decision 1: [seg1, seg0]; its +45 frame: [seg1 rolled by -9, seg0].
    np.testing.assert_array_equal(lidar[3], np.stack([src.frames[OBS_LIDAR][1],
                                                      src.frames[OBS_LIDAR][0]]))
    np.testing.assert_array_equal(lidar[4, 0], np.roll(src.frames[OBS_LIDAR][1], -9))
    np.testing.assert_array_equal(lidar[4, 1], src.frames[OBS_LIDAR][0])
    np.testing.assert_array_equal(lidar[5, 0], np.roll(src.frames[OBS_LIDAR][1], 9))
    assert not lidar[:3, 1].any() and not ep.frames[OBS_BEARING_STACK][:3, 1].any()
    assert ep.frames[OBS_SEMANTIC_STACK][4, 0].tolist().index(1.0) == (3 - 9) % 72
    np.testing.assert_allclose(ep.frames[OBS_DISTANCE_STACK][3:6, 1],
                               src.frames[OBS_GOAL][0, 1])
    # Corrective pose: yaw +-45 deg, bearing shifted the other way, distance kept.
    np.testing.assert_allclose(ep.frames[OBS_STATE][1, 2] - ep.frames[OBS_STATE][0, 2],
                               np.radians(45), atol=1e-6)
    np.testing.assert_allclose(ep.frames[OBS_GOAL][1, 0] - ep.frames[OBS_GOAL][0, 0],
                               -np.radians(45), atol=1e-6)
    np.testing.assert_allclose(ep.frames[OBS_GOAL][1:3, 1], ep.frames[OBS_GOAL][0, 1])
    assert ep.metadata.extra["frames_per_decision"] == 3
    assert ep.metadata.world == src.metadata.world and ep.metadata.source == "planner"


@pytest.mark.parametrize("name", ["planner_train", "human_train"])
def test_train_datasets_load_offline_and_stats_match(trained, name):
    root = trained.root / "datasets" / SUITE / name
    ds = load_lerobot(root)
    item = ds[1]
    assert tuple(item[OBS_LIDAR_STACK].shape) == (2, 72)
    assert int(item[FRAME_TYPE]) == 1
    assert check_stats(root) == []
    episodes = read_episodes(root)
    stored = load_stored_stats(root)
    stack = np.concatenate([ep.frames[OBS_DISTANCE_STACK] for ep in episodes])
    np.testing.assert_allclose(stored[OBS_DISTANCE_STACK]["mean"], stack.mean(axis=0), rtol=1e-5)
    frame_type = np.concatenate([ep.frames[FRAME_TYPE] for ep in episodes]).astype(float)
    np.testing.assert_allclose(stored[FRAME_TYPE]["mean"], [frame_type.mean()], rtol=1e-6)
    if name == "planner_train":  # main and corrective frames only: 3 per decision
        np.testing.assert_allclose(stored[FRAME_TYPE]["mean"], [1.0])
        assert frame_type.size == 3 * sum(len(e.frames[ACTION]) // 3 for e in episodes)
    else:  # and the lateral frames of the default augmentation
        assert np.isin(frame_type, (3, 4)).any()


def test_disabled_augmentation_keeps_main_frames_only(tmp_path):
    # The second planner episode has a single decision: a 1-frame episode with 2-D stacks.
    project = build_raw_project(tmp_path, short_planner_decisions=1)
    project.params.augment.enabled = False
    run_stage(project, "segment")
    run_stage(project, "augment")
    train = read_episodes(tmp_path / "datasets" / SUITE / "human_train")
    assert [ep.num_frames for ep in train if ep.metadata.extra["segment_phase"] == 0] == [2, 2]
    assert {t for ep in train for t in ep.frames[FRAME_TYPE].ravel().tolist()} == {0}
    planner_root = tmp_path / "datasets" / SUITE / "planner_train"
    planner = read_episodes(planner_root)
    assert [ep.num_frames for ep in planner] == [3, 1]
    assert tuple(load_lerobot(planner_root)[3][OBS_LIDAR_STACK].shape) == (2, 72)
    assert load_stored_stats(planner_root)[OBS_LIDAR_STACK]["mean"].shape == (72,)
    assert check_stats(planner_root) == []


def test_segment_and_augment_datasets_record_stage_provenance(trained):
    from bcnav_pipeline.stages import augment, segment

    root = trained.root / "datasets" / SUITE
    for stage, name in ((segment, "planner_segments"), (augment, "human_train")):
        made_by = read_provenance(root / name)["provenance"]
        assert made_by["stage"] == stage.NAME
        assert made_by["params"] == trained.params.slice(stage.STAGE.params)
        assert "git_sha" not in made_by and "git_dirty" not in made_by
        assert made_by["suite"] == SUITE and made_by["kind"] == name.split("_")[0]
    assert read_provenance(root / "human_train")["provenance"]["stack_size"] == 2


def test_lateral_frames_are_rescanned_in_the_world_for_human_data_only(tmp_path):
    from bcnav_pipeline.actions import nearest_class, world_to_robot
    from bcnav_pipeline.sim import Simulation
    from bcnav_pipeline.transforms.lateral import shift_sideways
    from bcnav_pipeline.worlds import load_world

    project = build_raw_project(tmp_path, all_phases=False)
    project.params.augment.lateral_shift_m = 0.5
    run_stage(project, "segment")
    run_stage(project, "augment")
    root = tmp_path / "datasets" / SUITE
    left, right = FRAME_TYPES.index("lateral_left"), FRAME_TYPES.index("lateral_right")
    planner = read_episodes(root / "planner_train")
    assert {t for ep in planner for t in ep.frames[FRAME_TYPE].ravel().tolist()} == {0, 1, 2}
    seg = read_episodes(root / "human_segments")
    train = read_episodes(root / "human_train")
    straight, src = train[0], seg[0]  # two decisions 2 m apart along +x from (1, 1)
    types = straight.frames[FRAME_TYPE].ravel().tolist()
    # 0.5 m to the right of (1, 1) the footprint touches the world's boundary wall
    assert types == [0, 1, 2, left, 0, 1, 2]
    assert straight.metadata.extra["lateral_frames"] == 1
    row = types.index(left)
    pose = shift_sideways(src.frames[OBS_STATE][:1].astype(np.float64), 0.5)[0]
    np.testing.assert_allclose(straight.frames[OBS_STATE][row], pose, atol=1e-6)
    with Simulation(load_world("simple_train"), project.params.sim, seed=0) as sim:
        scan = sim.scan(pose=pose)
        assert sim.in_collision(shift_sideways(src.frames[OBS_STATE][:1].astype(np.float64), -0.5)[0])
    np.testing.assert_array_equal(straight.frames[OBS_LIDAR_STACK][row, 0], scan.lidar_m)
    np.testing.assert_array_equal(straight.frames[OBS_SEMANTIC_STACK][row, 0], scan.semantic)
    assert not straight.frames[OBS_LIDAR_STACK][row, 1].any()  # before the first decision
    end_xy = src.frames[OBS_STATE][1, :2].astype(np.float64)
    assert straight.frames[ACTION][row, 0] == nearest_class(world_to_robot(end_xy, pose),
                                                             project.params.actions) == 3
    assert read_provenance(root / "human_train")["provenance"]["lateral_shift_m"] == 0.5
    assert read_provenance(root / "planner_train")["provenance"]["lateral_shift_m"] == 0.0
    assert check_stats(root / "human_train") == []
