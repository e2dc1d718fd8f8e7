"""The baselines' per-tick controller: columns kept in place equal the StateStack columns, row by
row for a batch of trials in lockstep."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from bcnav_pipeline.constants import (
    OBS_BEARING_STACK,
    OBS_DISTANCE_STACK,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_LIDAR_STACK,
    OBS_SEMANTIC,
    OBS_SEMANTIC_STACK,
)
from bcnav_pipeline.evaluation.controllers import (
    ControlFrames,
    PolicyVelocityController,
    stacked_columns,
)
from bcnav_pipeline.features import State, StateStack, goal_features
from bcnav_pipeline.policies import default_config, make_policy


def _frames(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        lidar = rng.uniform(0.0, 10.0, 72).astype(np.float32)
        semantic = (rng.random(72) < 0.2).astype(np.float32)
        pose = np.array([rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-3, 3)])
        yield lidar, semantic, pose, np.array([3.0, -2.0])


def _reference_columns(stack: StateStack, lidar, semantic, pose, goal) -> dict[str, torch.Tensor]:
    """The columns as the controller used to build them, from a StateStack."""
    bearing, distance = goal_features(pose, goal)
    columns = stacked_columns(stack.push(State(lidar, semantic, bearing, distance)))
    columns[OBS_LIDAR] = torch.from_numpy(lidar[None])
    columns[OBS_SEMANTIC] = torch.from_numpy(semantic[None])
    columns[OBS_GOAL] = torch.tensor([[bearing, distance]], dtype=torch.float32)
    return columns


@pytest.mark.parametrize("m", [1, 2, 3])
def test_control_frames_equal_the_state_stack_columns(m):
    frames, stack = ControlFrames(m, 72, 20), StateStack(m=m, num_beams=72, bearing_bins=20)
    for k, frame in enumerate(_frames(7)):
        if k == 4:  # a new trial
            frames.reset()
            stack.reset()
        lidar, semantic, pose, goal = frame
        got = frames.push(lidar[None], semantic[None], pose[None], goal)
        expected = _reference_columns(stack, *frame)
        assert got.keys() == expected.keys()
        for key, value in expected.items():
            assert got[key].dtype == value.dtype and got[key].shape == value.shape
            assert got[key].numpy().tobytes() == value.numpy().tobytes(), key


def test_control_frames_keep_only_the_processor_columns():
    frames = ControlFrames(2, 72, 20, keys=(OBS_LIDAR_STACK, OBS_SEMANTIC_STACK))
    lidar, semantic, pose, goal = next(_frames(1))
    columns = frames.push(lidar[None], semantic[None], pose[None], goal)
    assert set(columns) == {OBS_LIDAR_STACK, OBS_SEMANTIC_STACK}
    assert columns[OBS_LIDAR_STACK].shape == (1, 2, 72)
    assert set(ControlFrames(1, 72, 20, keys=(OBS_GOAL, OBS_LIDAR)).push(
        lidar[None], semantic[None], pose[None], goal)) == {OBS_GOAL, OBS_LIDAR}
    assert OBS_BEARING_STACK in ControlFrames(2, 72, 20).columns
    assert OBS_DISTANCE_STACK in ControlFrames(2, 72, 20).columns
    with pytest.raises(ValueError, match="shape"):
        frames.push(lidar[None, :10], semantic[None], pose[None], goal)
    with pytest.raises(ValueError, match="shape"):  # a batch of one has one row
        frames.push(np.stack([lidar, lidar]), np.stack([semantic, semantic]), np.stack([pose, pose]), goal)


def test_control_frames_without_semantic_columns_accept_lidar_only_frames():
    lidar, _semantic, pose, goal = next(_frames(1))
    lidar_goal = ControlFrames(1, 72, 20, keys=(OBS_GOAL, OBS_LIDAR))
    assert not lidar_goal.needs_semantic
    with_none = lidar_goal.push(lidar[None], None, pose[None], goal)
    assert set(with_none) == {OBS_GOAL, OBS_LIDAR}
    stacked = ControlFrames(2, 72, 20, keys=(OBS_LIDAR_STACK, OBS_SEMANTIC_STACK))
    assert stacked.needs_semantic
    with pytest.raises(ValueError, match="reads the semantic vector"):
        stacked.push(lidar[None], None, pose[None], goal)


@pytest.mark.parametrize("m", [1, 2])
def test_control_frames_rows_are_independent_trials(m):
    """Three trials in lockstep; the middle one ends after two ticks (``keep``): each row stays
    equal to its own trial's StateStack columns."""
    frames = ControlFrames(m, 72, 20)
    frames.reset(3)
    stacks = [StateStack(m=m, num_beams=72, bearing_bins=20) for _ in range(3)]
    streams = [list(_frames(5, seed=trial)) for trial in range(3)]
    rows = [0, 1, 2]
    for tick in range(5):
        if tick == 2:
            frames.keep(np.array([0, 2]))
            rows = [0, 2]
        batch = [streams[trial][tick] for trial in rows]
        got = frames.push(*(np.stack([f[i] for f in batch]) for i in range(3)), batch[0][3])
        for row, trial in enumerate(rows):
            expected = _reference_columns(stacks[trial], *streams[trial][tick])
            for key, value in expected.items():
                assert got[key][row].numpy().tobytes() == value[0].numpy().tobytes(), (key, tick, trial)


def _baseline(method: str):
    torch.manual_seed(0)
    config = default_config(method)
    stats = {"bojarski": {OBS_LIDAR_STACK: {"mean": [4.0], "std": [2.5]}},
             "pfeiffer": {"sector_minima_m": {"mean": [3.0], "std": [2.0]},
                          "goal_distance_m": {"mean": [5.0], "std": [3.0]}}}[method]
    policy = make_policy(method, config, stats)
    policy.eval()
    return config, policy


@pytest.mark.parametrize("method", ["bojarski", "pfeiffer"])
def test_velocity_controller_commands_equal_predict_on_the_stacked_columns(method):
    config, policy = _baseline(method)
    controller = PolicyVelocityController(policy, 72, 20)
    stack = StateStack(m=int(getattr(config, "stack_size", 1)), num_beams=72, bearing_bins=20)
    for lidar, semantic, pose, goal in _frames(5, seed=1):
        out = controller.commands(lidar[None], semantic[None], pose[None], goal)
        expected = policy.predict(_reference_columns(stack, lidar, semantic, pose, goal)).reshape(-1)
        assert out.dtype == np.float64 and out.shape == (1, 2)
        assert out[0].tolist() == [float(expected[0]), float(expected[1])]


@pytest.mark.parametrize("method", ["bojarski", "pfeiffer"])
def test_velocity_controller_batch_rows_match_single_trials(method):
    """A batch's rows are its trials' commands up to the float rounding of a batched forward."""
    _config, policy = _baseline(method)
    together, alone = PolicyVelocityController(policy, 72, 20), [
        PolicyVelocityController(policy, 72, 20) for _ in range(4)]
    together.reset(4)
    streams = [list(_frames(4, seed=10 + trial)) for trial in range(4)]
    for tick in range(4):
        batch = [streams[trial][tick] for trial in range(4)]
        out = together.commands(*(np.stack([f[i] for f in batch]) for i in range(3)), batch[0][3])
        single = np.concatenate([c.commands(f[0][None], f[1][None], f[2][None], f[3])
                                 for c, f in zip(alone, batch, strict=True)])
        np.testing.assert_allclose(out, single, rtol=1e-5, atol=1e-6)
