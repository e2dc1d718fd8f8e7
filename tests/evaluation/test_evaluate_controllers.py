"""The baselines' per-tick controller: columns kept in place equal the StateStack columns."""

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
        got = frames.push(*frame)
        expected = _reference_columns(stack, *frame)
        assert got.keys() == expected.keys()
        for key, value in expected.items():
            assert got[key].dtype == value.dtype and got[key].shape == value.shape
            assert got[key].numpy().tobytes() == value.numpy().tobytes(), key


def test_control_frames_keep_only_the_processor_columns():
    frames = ControlFrames(2, 72, 20, keys=(OBS_LIDAR_STACK, OBS_SEMANTIC_STACK))
    lidar, semantic, pose, goal = next(_frames(1))
    columns = frames.push(lidar, semantic, pose, goal)
    assert set(columns) == {OBS_LIDAR_STACK, OBS_SEMANTIC_STACK}
    assert columns[OBS_LIDAR_STACK].shape == (1, 2, 72)
    assert set(ControlFrames(1, 72, 20, keys=(OBS_GOAL, OBS_LIDAR)).push(lidar, semantic, pose, goal)) \
        == {OBS_GOAL, OBS_LIDAR}
    assert OBS_BEARING_STACK in ControlFrames(2, 72, 20).columns
    assert OBS_DISTANCE_STACK in ControlFrames(2, 72, 20).columns
    with pytest.raises(ValueError, match="shape"):
        frames.push(lidar[:10], semantic, pose, goal)


def test_control_frames_without_semantic_columns_accept_lidar_only_frames():
    lidar, _semantic, pose, goal = next(_frames(1))
    lidar_goal = ControlFrames(1, 72, 20, keys=(OBS_GOAL, OBS_LIDAR))
    assert not lidar_goal.needs_semantic
    with_none = lidar_goal.push(lidar, None, pose, goal)
    assert set(with_none) == {OBS_GOAL, OBS_LIDAR}
    stacked = ControlFrames(2, 72, 20, keys=(OBS_LIDAR_STACK, OBS_SEMANTIC_STACK))
    assert stacked.needs_semantic
    with pytest.raises(ValueError, match="reads the semantic vector"):
        stacked.push(lidar, None, pose, goal)


@pytest.mark.parametrize("method", ["bojarski", "pfeiffer"])
def test_velocity_controller_commands_equal_predict_on_the_stacked_columns(method):
    torch.manual_seed(0)
    config = default_config(method)
    stats = {"bojarski": {OBS_LIDAR_STACK: {"mean": [4.0], "std": [2.5]}},
             "pfeiffer": {"sector_minima_m": {"mean": [3.0], "std": [2.0]},
                          "goal_distance_m": {"mean": [5.0], "std": [3.0]}}}[method]
    policy = make_policy(method, config, stats)
    policy.eval()
    controller = PolicyVelocityController(policy, 72, 20)
    stack = StateStack(m=int(getattr(config, "stack_size", 1)), num_beams=72, bearing_bins=20)
    for frame in _frames(5, seed=1):
        v, w = controller.command(*frame)
        out = policy.predict(_reference_columns(stack, *frame)).reshape(-1)
        assert (v, w) == (float(out[0]), float(out[1]))
        assert isinstance(v, float) and isinstance(w, float)
