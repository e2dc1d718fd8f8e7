"""Corrective frames and m-stacking (bcnav_pipeline.transforms.augment), paper §4.2.1."""

import doctest
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import bcnav_pipeline.transforms.augment as augment_module
from bcnav_pipeline.config import ActionParams
from bcnav_pipeline.constants import FRAME_TYPES
from bcnav_pipeline.features import bearing_bin
from bcnav_pipeline.transforms.augment import (
    DecisionSamples,
    augment_episode,
    corrective_action,
    rotate_samples,
    stack_frames,
)

P = ActionParams()
DEG45 = math.radians(45.0)


def _samples(k: int = 3) -> DecisionSamples:
    """k hand-built decisions: lidar row k = 100*k + beam index, one semantic hit per row."""
    lidar = 100.0 * np.arange(k)[:, None] + np.arange(72.0)[None, :]
    semantic = np.zeros((k, 72))
    semantic[np.arange(k), np.arange(k)] = 1.0  # decision k sees a target at beam k
    return DecisionSamples(
        pose_xyyaw=np.array([[1.0 + i, 2.0, 0.1 * i] for i in range(k)]),
        lidar_m=lidar,
        semantic=semantic,
        bearing_rad=np.radians([0.0, 90.0, -170.0][:k]),
        distance_m=np.array([5.0, 4.0, 3.0][:k]),
        action=np.array([4, 1, 7][:k]),
    )


def test_docstring_examples_hold():
    result = doctest.testmod(augment_module)
    assert result.attempted > 0 and result.failed == 0


def test_corrective_action_shifts_by_two_classes_and_clamps():
    # +45 deg CCW: the demonstrated direction is 45 deg further clockwise -> class - 2.
    assert [corrective_action(c, DEG45, P) for c in range(9)] == [0, 0, 0, 1, 2, 3, 4, 5, 6]
    # -45 deg (CW): the direction is further CCW -> class + 2.
    assert [corrective_action(c, -DEG45, P) for c in range(9)] == [2, 3, 4, 5, 6, 7, 8, 8, 8]


def test_corrective_action_points_back_at_the_demonstrated_world_direction():
    # Robot at yaw 0 demonstrated class 6 (45 deg left). Turned +45 deg, the same world
    # direction (45 deg) is dead ahead -> class 4.
    assert corrective_action(6, DEG45, P) == 4
    # Turned -45 deg, that direction is 90 deg to the left -> class 8.
    assert corrective_action(6, -DEG45, P) == 8


def test_plus_45_rolls_beams_clockwise_by_9():
    s = _samples()
    r = rotate_samples(s, DEG45, P)
    # Turning left by 45 deg: what beam 9 (45 deg left) saw is now dead ahead (beam 0), what was
    # dead ahead is at beam 63 (45 deg right).
    assert r.lidar_m[0, 0] == s.lidar_m[0, 9]
    assert r.lidar_m[0, 63] == s.lidar_m[0, 0]
    assert r.semantic[1].tolist().index(1.0) == (1 - 9) % 72  # beam 1 -> beam 64
    np.testing.assert_allclose(np.degrees(r.bearing_rad), [-45.0, 45.0, 145.0], atol=1e-9)
    np.testing.assert_array_equal(r.distance_m, s.distance_m)
    assert r.action.tolist() == [2, 0, 5]
    np.testing.assert_allclose(r.pose_xyyaw[:, :2], s.pose_xyyaw[:, :2])
    np.testing.assert_allclose(r.pose_xyyaw[:, 2], s.pose_xyyaw[:, 2] + DEG45)


def test_minus_45_rolls_beams_counterclockwise_by_9_and_wraps_bearing():
    s = _samples()
    r = rotate_samples(s, -DEG45, P)
    assert r.lidar_m[0, 9] == s.lidar_m[0, 0]
    assert r.lidar_m[0, 0] == s.lidar_m[0, 63]
    # -170 deg + 45 deg = -125 deg; 90 + 45 = 135.
    np.testing.assert_allclose(np.degrees(r.bearing_rad), [45.0, 135.0, -125.0], atol=1e-9)
    assert r.action.tolist() == [6, 3, 8]
    # A bearing of 170 deg rotated by -45 deg wraps to -145 deg.
    s2 = DecisionSamples(np.zeros((1, 3)), np.zeros((1, 72)), np.zeros((1, 72)),
                         np.radians([170.0]), np.ones(1), np.array([4]))
    assert math.degrees(rotate_samples(s2, -DEG45, P).bearing_rad[0]) == pytest.approx(-145.0)


def test_rotation_must_be_a_whole_number_of_beams():
    with pytest.raises(ValueError, match="not a multiple"):
        rotate_samples(_samples(), math.radians(44.0), P)


def test_stack_frames_zero_pads_at_episode_start_for_m3():
    main = np.array([[1.0], [2.0], [3.0]])
    out = stack_frames(main + 10, main, 3)
    assert out[:, :, 0].tolist() == [[11, 0, 0], [12, 1, 0], [13, 2, 1]]


def test_augmented_episode_layout_and_corrective_stacking_rule():
    s = _samples()
    t = augment_episode(s, P, stack_size=2, bearing_bins=20)
    assert len(t) == 9
    assert [FRAME_TYPES[i] for i in t.frame_type[:3]] == [
        "main", "corrective_+45", "corrective_-45"]
    assert t.decision_index.tolist() == [0, 0, 0, 1, 1, 1, 2, 2, 2]
    assert t.action.tolist() == [4, 2, 6, 1, 0, 3, 7, 5, 8]
    assert t.lidar_stack.shape == (9, 2, 72) and t.lidar_stack.dtype == np.float32
    assert t.semantic_stack.shape == (9, 2, 72)
    assert t.bearing_bins_stack.shape == (9, 2, 20)
    assert t.distance_stack.shape == (9, 2)
    plus = rotate_samples(s, DEG45, P)
    minus = rotate_samples(s, -DEG45, P)
    # Decision 0: previous slot all zero for every frame type (episode start).
    for row in range(3):
        assert not t.lidar_stack[row, 1].any() and not t.bearing_bins_stack[row, 1].any()
        assert t.distance_stack[row, 1] == 0.0
    # Decision 1: main = [main1, main0]; corrective = [rotated1, main0] (not rotated0).
    np.testing.assert_array_equal(t.lidar_stack[3], np.stack([s.lidar_m[1], s.lidar_m[0]]))
    np.testing.assert_array_equal(t.lidar_stack[4], np.stack([plus.lidar_m[1], s.lidar_m[0]]))
    np.testing.assert_array_equal(t.lidar_stack[5], np.stack([minus.lidar_m[1], s.lidar_m[0]]))
    np.testing.assert_array_equal(t.semantic_stack[4, 1], s.semantic[0])
    # Bearing bins: main decision 1 at 90 deg -> bin 5; +45 -> 45 deg -> bin 2.5 -> 3 (CCW tie),
    # -45 -> 135 deg -> bin 7.5 -> 8; previous slot is main decision 0 (0 deg -> bin 0).
    assert np.argmax(t.bearing_bins_stack[3, 0]) == 5 == bearing_bin(math.radians(90))
    assert np.argmax(t.bearing_bins_stack[4, 0]) == bearing_bin(math.radians(45))
    assert np.argmax(t.bearing_bins_stack[5, 0]) == bearing_bin(math.radians(135))
    assert all(np.argmax(t.bearing_bins_stack[r, 1]) == 0 for r in (3, 4, 5))
    assert t.bearing_bins_stack[3:6].sum(axis=2).tolist() == [[1, 1]] * 3
    # Distance kept across frames.
    assert t.distance_stack[6:9].tolist() == [[3.0, 4.0]] * 3


def test_without_corrective_frames_only_main_samples_remain():
    t = augment_episode(_samples(), P, corrective=False)
    assert t.frame_type.tolist() == [0, 0, 0]
    assert t.action.tolist() == [4, 1, 7]


def test_empty_episode_gives_no_samples():
    t = augment_episode(_samples(0), P)
    assert len(t) == 0 and t.lidar_stack.shape == (0, 2, 72)


@settings(max_examples=60, deadline=None)
@given(
    lidar=st.lists(st.floats(0.0, 10.0), min_size=72, max_size=72),
    hits=st.lists(st.booleans(), min_size=72, max_size=72),
    bearing_deg=st.floats(-179.9, 180.0),
    distance_m=st.floats(0.0, 50.0),
    action=st.integers(2, 8),
    k_beams=st.sampled_from([9, 18, -9]),
)
def test_rotating_by_plus_then_minus_gives_back_the_original(
    lidar, hits, bearing_deg, distance_m, action, k_beams
):
    offset = math.radians(5.0 * k_beams)
    s = DecisionSamples(
        np.array([[0.5, -1.0, 0.3]]), np.array([lidar]), np.array([hits], dtype=float),
        np.radians([bearing_deg]), np.array([distance_m]), np.array([action]),
    )
    back = rotate_samples(rotate_samples(s, offset, P), -offset, P)
    np.testing.assert_array_equal(back.lidar_m, s.lidar_m)
    np.testing.assert_array_equal(back.semantic, s.semantic)
    np.testing.assert_array_equal(back.distance_m, s.distance_m)
    d = back.bearing_rad - s.bearing_rad
    assert abs(math.atan2(math.sin(d[0]), math.cos(d[0]))) < 1e-9
    np.testing.assert_allclose(back.pose_xyyaw, s.pose_xyyaw, atol=1e-12)
    # The action comes back too unless the first rotation clamped it at the fan's end.
    shifted = s.action[0] - round(math.degrees(offset) / 22.5)
    if 0 <= shifted <= 8:
        assert back.action.tolist() == s.action.tolist()
