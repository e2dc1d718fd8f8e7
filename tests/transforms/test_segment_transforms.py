"""2 m segmentation and planner-decision selection (bcnav_pipeline.transforms.segment)."""

import doctest
import math

import numpy as np
import pytest

import bcnav_pipeline.transforms.segment as segment_module
from bcnav_pipeline.config import ActionParams
from bcnav_pipeline.transforms.segment import (
    cut_by_displacement,
    label_displacements,
    segment_human_episode,
    select_planner_decisions,
    take_frames,
)

P = ActionParams()


def test_docstring_examples_hold():
    result = doctest.testmod(segment_module)
    assert result.attempted > 0 and result.failed == 0


def test_straight_line_at_0_1_m_per_frame_gives_2_m_segments_and_a_tail():
    xy = np.stack([np.arange(0, 51) * 0.1, np.zeros(51)], axis=1)  # 0 .. 5.0 m
    starts, ends, tail = cut_by_displacement(xy, 2.0)
    assert starts.tolist() == [0, 20]
    assert ends.tolist() == [20, 40]
    assert tail == 10  # frames 41..50 (1.0 m) are dropped
    assert starts.dtype == np.int64


def test_segment_ends_at_first_frame_reaching_the_displacement():
    xy = np.array([[0, 0], [1.9, 0], [1.99, 0.5], [3.0, 0]])
    starts, ends, tail = cut_by_displacement(xy, 2.0)
    # |(1.99, 0.5)| = 2.052 >= 2 -> frame 2 ends the first segment; (3,0) is 1.1 m from it.
    assert starts.tolist() == [0] and ends.tolist() == [2] and tail == 1


def test_displacement_is_straight_line_not_path_length():
    # Drive a 1 m square loop: 4 m of path but never 2 m away from the start.
    xy = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0, 0]], dtype=float)
    starts, _, tail = cut_by_displacement(xy, 2.0)
    assert len(starts) == 0 and tail == 4


def test_no_tail_when_last_frame_closes_a_segment():
    xy = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0]], dtype=float)
    starts, ends, tail = cut_by_displacement(xy, 2.0)
    assert starts.tolist() == [0, 2] and ends.tolist() == [2, 4] and tail == 0


def test_empty_and_single_frame_episodes():
    assert cut_by_displacement(np.zeros((0, 2)), 2.0)[2] == 0
    starts, _, tail = cut_by_displacement(np.zeros((1, 2)), 2.0)
    assert len(starts) == 0 and tail == 0


def test_nonpositive_displacement_is_rejected():
    with pytest.raises(ValueError, match="displacement_m must be positive"):
        cut_by_displacement(np.zeros((3, 2)), 0.0)


@pytest.mark.parametrize(
    ("displacement_robot_deg", "expected_class"),
    [(0.0, 4), (22.5, 5), (45.0, 6), (90.0, 8), (-22.5, 3), (-45.0, 2), (-90.0, 0), (10.0, 4),
     (12.0, 5), (-80.0, 0)],
)
def test_label_is_the_nearest_waypoint_in_the_start_robot_frame(displacement_robot_deg,
                                                                 expected_class):
    yaw = math.radians(30.0)  # robot heading 30 deg CCW in the world
    world_angle = yaw + math.radians(displacement_robot_deg)
    start = np.array([1.0, 2.0, yaw])
    end = np.array([1.0 + 2 * math.cos(world_angle), 2.0 + 2 * math.sin(world_angle), 0.0])
    label = label_displacements(np.stack([start, end]), np.array([0]), np.array([1]), P)
    assert label.tolist() == [expected_class]


def test_left_turn_is_a_higher_class_than_right_turn():
    # Robot facing +y (yaw 90 deg); moving toward -x is to its left (CCW).
    poses = np.array([[0, 0, math.pi / 2], [-2, 0.0, 0.0]])
    assert label_displacements(poses, np.array([0]), np.array([1]), P).tolist() == [8]
    poses = np.array([[0, 0, math.pi / 2], [2, 0.0, 0.0]])
    assert label_displacements(poses, np.array([0]), np.array([1]), P).tolist() == [0]


def test_human_episode_segments_an_arc():
    # Quarter circle of radius 4 m turning left, sampled every 1 deg.
    theta = np.radians(np.arange(0, 91))
    poses = np.stack([4 * np.sin(theta), 4 * (1 - np.cos(theta)), theta], axis=1)
    seg = segment_human_episode(poses, 2.0, P)
    # Chord of 2 m on a 4 m circle subtends 2*asin(0.25) = 28.96 deg -> first frame at 29 deg.
    assert seg.start_index.tolist() == [0, 29, 58]
    assert seg.end_index.tolist() == [29, 58, 87]
    # Each chord leaves the heading at half the subtended angle, 14.5 deg left, which is nearer
    # to class 5 (22.5 deg, 8 deg off) than to class 4 (0 deg, 14.5 deg off).
    assert seg.action.tolist() == [5, 5, 5]
    assert seg.tail_frames == 3 and seg.tail_dropped
    assert seg.num_decisions == 3


def test_planner_decisions_take_the_class_at_each_marker():
    mask = np.array([True, False, True, False, False, True])
    cls = np.array([1, 1, 7, 7, 7, 0])
    seg = select_planner_decisions(mask, cls)
    assert seg.start_index.tolist() == [0, 2, 5]
    assert seg.end_index.tolist() == [2, 5, 5]
    assert seg.action.tolist() == [1, 7, 0] and seg.action.dtype == np.int64
    assert seg.tail_frames == 0


def test_planner_decisions_without_markers_and_length_mismatch():
    seg = select_planner_decisions(np.zeros(4, dtype=bool), np.zeros(4))
    assert seg.num_decisions == 0
    with pytest.raises(ValueError, match="decision mask has 3 frames, classes 2"):
        select_planner_decisions(np.ones(3, dtype=bool), np.zeros(2))


def test_take_frames_keeps_row_shapes():
    cols = {"lidar": np.arange(12.0).reshape(4, 3), "cls": np.array([0, 1, 2, 3])}
    out = take_frames(cols, np.array([1, 3]))
    assert out["lidar"].tolist() == [[3.0, 4.0, 5.0], [9.0, 10.0, 11.0]]
    assert out["cls"].tolist() == [1, 3]
