"""Goal features, bearing encoding, the temporal stack and rotations (bcnav_pipeline.features)."""

import math

import numpy as np
import pytest

from bcnav_pipeline.config import FeatureParams
from bcnav_pipeline.features import (
    State,
    StateStack,
    bearing_bin,
    decode_bearing,
    encode_bearing,
    goal_features,
    roll_beams,
    rotate_state,
    stack_states,
    wrap_angle_rad,
    yaw_to_shift_bins,
)


def test_wrap_angle_range():
    assert wrap_angle_rad(math.pi) == pytest.approx(math.pi)
    assert wrap_angle_rad(-math.pi) == pytest.approx(math.pi)
    assert wrap_angle_rad(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    np.testing.assert_allclose(wrap_angle_rad(np.array([0.1, 2 * math.pi + 0.1])), [0.1, 0.1])


def test_wrap_angle_of_a_float_is_the_array_forms_value_bit_for_bit():
    rng = np.random.default_rng(0)
    angles = np.concatenate([rng.normal(0.0, 10.0, 2000), np.arange(-8, 9) * (math.pi / 2),
                             [0.0, -0.0, 1e-300, -1e-300, 1e10, -1e10]])
    batch = wrap_angle_rad(angles)
    for angle, expected in zip(angles.tolist(), batch.tolist()):
        got = wrap_angle_rad(angle)
        assert type(got) is float
        assert got == expected and math.copysign(1.0, got) == math.copysign(1.0, expected)
    assert wrap_angle_rad(np.float64(7.0)) == wrap_angle_rad(np.array([7.0]))[0]


def test_goal_features_ahead_left_right_behind():
    pose = np.array([1.0, 1.0, math.pi / 2])  # facing +y
    b, d = goal_features(pose, np.array([1.0, 4.0]))
    assert (b, d) == pytest.approx((0.0, 3.0))
    assert goal_features(pose, np.array([-1.0, 1.0]))[0] == pytest.approx(math.pi / 2)  # left
    assert goal_features(pose, np.array([3.0, 1.0]))[0] == pytest.approx(-math.pi / 2)  # right
    assert goal_features(pose, np.array([1.0, -2.0]))[0] == pytest.approx(math.pi)  # behind
    assert goal_features(pose, np.array([1.0, 1.0])) == (0.0, 0.0)


def test_encode_bearing_bins():
    assert encode_bearing(0.0).shape == (20,)
    assert encode_bearing(0.0).dtype == np.float32
    assert encode_bearing(0.0).sum() == 1.0
    assert bearing_bin(0.0) == 0
    assert bearing_bin(math.radians(8.9)) == 0
    assert bearing_bin(math.radians(-8.9)) == 0
    assert bearing_bin(math.radians(9.0)) == 1  # boundary goes CCW
    assert bearing_bin(math.radians(-9.0)) == 0
    assert bearing_bin(math.pi / 2) == 5
    assert bearing_bin(math.pi) == 10
    assert bearing_bin(-math.pi / 2) == 15
    assert bearing_bin(math.radians(-20)) == 19
    assert np.argmax(encode_bearing(math.radians(36.0))) == 2


def test_decode_is_inverse_within_half_a_bin():
    for deg in np.linspace(-179.0, 180.0, 97):
        rad = math.radians(deg)
        err = wrap_angle_rad(decode_bearing(encode_bearing(rad)) - rad)
        assert abs(err) <= math.radians(9.0) + 1e-9
    assert decode_bearing(encode_bearing(math.radians(90))) == pytest.approx(math.pi / 2)
    assert decode_bearing(encode_bearing(math.pi)) == pytest.approx(math.pi)
    with pytest.raises(ValueError, match="all-zero"):
        decode_bearing(np.zeros(20))


def _state(k: float) -> State:
    lidar = np.full(72, k, dtype=np.float32)
    sem = np.zeros(72, dtype=np.float32)
    sem[int(k) % 72] = 1.0
    return State(lidar_m=lidar, semantic=sem, bearing_rad=math.radians(90), distance_m=k)


def test_stack_zero_initialised_and_index_0_is_current():
    stack = StateStack(m=2)
    s = stack.push(_state(3.0))
    assert s.f_l.shape == (2, 72) and s.f_c.shape == (2, 72)
    assert s.f_B.shape == (2, 20) and s.f_D.shape == (2,)
    assert np.all(s.f_l[0] == 3.0) and np.all(s.f_l[1] == 0.0)
    assert np.all(s.f_B[1] == 0.0) and s.f_B[0, 5] == 1.0
    assert s.f_D.tolist() == [3.0, 0.0]
    s = stack.push(_state(5.0))
    assert s.f_D.tolist() == [5.0, 3.0]
    s = stack.push(_state(7.0))
    assert s.f_D.tolist() == [7.0, 5.0]
    assert s.f_c[0, 7] == 1.0 and s.f_c[1, 5] == 1.0
    stack.reset()
    assert np.all(stack.current().f_D == 0.0)


def test_stack_returns_copies_and_checks_shapes():
    stack = StateStack.from_params(FeatureParams(stack_size=3))
    first = stack.push(_state(1.0))
    stack.push(_state(2.0))
    assert first.f_D.tolist() == [1.0, 0.0, 0.0]
    with pytest.raises(ValueError, match=r"\(72,\)"):
        stack.push(State(np.zeros(10), np.zeros(72), 0.0, 1.0))
    assert [s.f_D[0] for s in stack_states([_state(1.0), _state(2.0)])] == [1.0, 2.0]


def test_stack_push_without_copy_gives_views_of_the_same_values():
    copying, viewing = StateStack(m=2), StateStack(m=2)
    for d in (1.0, 2.0, 3.0):
        copied = copying.push(_state(d))
        viewed = viewing.push(_state(d), copy=False)
        for name in ("f_l", "f_c", "f_B", "f_D"):
            assert getattr(viewed, name).tobytes() == getattr(copied, name).tobytes()
    assert np.shares_memory(viewed.f_l, viewing.current().f_l) is False  # current() copies
    assert viewing.push(_state(4.0), copy=False).f_D is viewed.f_D  # the stack's own buffer


@pytest.mark.parametrize("m", [1, 2, 3])
def test_stack_push_gives_the_numpy_references_bytes(m):
    from oracles.stack_push import reference_push

    stack = StateStack(m=m)
    reference = StateStack(m=m).current()  # zeroed arrays of the same shapes
    rng = np.random.default_rng(m)
    for _ in range(40):
        state = State(rng.uniform(0.0, 30.0, 72), (rng.uniform(size=72) > 0.7).astype(float),
                      float(rng.uniform(-4.0, 4.0)), float(rng.uniform(0.0, 40.0)))
        pushed = stack.push(state)
        reference_push(reference, state)
        for name in ("f_l", "f_c", "f_B", "f_D"):
            assert getattr(pushed, name).dtype == np.float32
            assert getattr(pushed, name).tobytes() == getattr(reference, name).tobytes(), name


def test_roll_beams_direction():
    vec = np.zeros(72)
    vec[0] = 1.0  # something dead ahead
    assert np.argmax(roll_beams(vec, 9)) == 9
    assert np.argmax(roll_beams(vec, -9)) == 63
    batch = np.stack([vec, vec])
    assert roll_beams(batch, 18)[1, 18] == 1.0


def test_rotate_state_plus_45_is_roll_minus_9():
    assert yaw_to_shift_bins(math.radians(45)) == -9
    assert yaw_to_shift_bins(math.radians(-45)) == 9
    with pytest.raises(ValueError, match="multiple"):
        yaw_to_shift_bins(math.radians(2.0))
    lidar = np.arange(72, dtype=np.float32)
    sem = np.zeros(72, dtype=np.float32)
    sem[0] = 1.0  # target dead ahead
    state = State(lidar_m=lidar, semantic=sem, bearing_rad=0.0, distance_m=4.0)
    left = rotate_state(state, math.radians(45))  # heading turned 45 deg CCW (left)
    # What was ahead is now 45 deg to the right: beam 72 - 9 = 63.
    assert np.argmax(left.semantic) == 63
    assert left.lidar_m[63] == 0.0 and left.lidar_m[0] == 9.0
    assert left.bearing_rad == pytest.approx(math.radians(-45))
    assert left.distance_m == 4.0
    right = rotate_state(state, math.radians(-45))
    assert np.argmax(right.semantic) == 9
    assert right.bearing_rad == pytest.approx(math.radians(45))
    back = rotate_state(left, math.radians(-45))
    np.testing.assert_array_equal(back.lidar_m, lidar)


def test_make_state_from_scan_pose_and_goal():
    from bcnav_pipeline.features import make_state

    state = make_state(np.ones(72), np.zeros(72), np.array([0.0, 0.0, math.pi / 2]), np.array([-2.0, 0.0]))
    assert state.bearing_rad == pytest.approx(math.pi / 2)
    assert state.distance_m == pytest.approx(2.0)
    assert state.lidar_m.dtype == np.float32
