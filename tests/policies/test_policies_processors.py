"""Processors: stats, normalisation, targets and actions in physical units."""

from __future__ import annotations

import math

import pytest
import torch

from bcnav_pipeline.constants import (
    ACTION,
    OBS_BEARING_STACK,
    OBS_DISTANCE_STACK,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_LIDAR_STACK,
    OBS_SEMANTIC_STACK,
)
from bcnav_pipeline.policies import compute_stats, default_config, make_policy
from bcnav_pipeline.policies.pfeiffer.configuration_pfeiffer import PfeifferConfig
from bcnav_pipeline.policies.pfeiffer.processor_pfeiffer import sector_minima
from bcnav_pipeline.policies.processor_base import ProcessorError


def decision_columns(n=4):
    return {
        OBS_LIDAR_STACK: torch.full((n, 2, 72), 3.0),
        OBS_SEMANTIC_STACK: torch.zeros(n, 2, 72),
        OBS_BEARING_STACK: torch.zeros(n, 2, 20),
        OBS_DISTANCE_STACK: torch.arange(2 * n, dtype=torch.float32).reshape(n, 2),
        ACTION: torch.arange(n).reshape(n, 1),
    }


def test_bc_stats_and_inputs():
    cols = decision_columns()
    config = default_config("bc")
    stats = compute_stats("bc", config, cols)
    assert stats[OBS_LIDAR_STACK]["mean"] == [3.0]
    assert stats[OBS_DISTANCE_STACK]["mean"] == [3.5]
    policy = make_policy("bc", config, stats)
    lidar, semantic, bearing, distance = policy.processor.inputs(cols)
    assert semantic.shape == (4, 2, 72) and bearing.shape == (4, 2, 20)
    assert lidar.abs().max() == 0.0  # (3 - 3) / std
    assert distance.mean().abs() < 1e-6 and abs(float(distance.std(unbiased=False)) - 1.0) < 1e-5
    assert torch.equal(policy.processor.targets(cols), torch.arange(4))
    assert policy.predict(cols).shape == (4,) and policy.predict(cols).dtype == torch.int64


def test_bc_rejects_out_of_range_classes_and_wrong_shapes():
    cols = decision_columns()
    processor = make_policy(
        "bc", default_config("bc"), compute_stats("bc", default_config("bc"), cols)
    ).processor
    with pytest.raises(ProcessorError, match=r"classes must be in \[0, 9\)"):
        processor.targets({**cols, ACTION: torch.tensor([[9]])})
    with pytest.raises(ProcessorError, match=r"expected per-sample shape \(2, 72\), got \(72,\)"):
        processor.inputs({**cols, OBS_LIDAR_STACK: torch.zeros(4, 72)})
    with pytest.raises(ProcessorError, match="missing column 'observation.semantic_stack'"):
        processor.inputs({k: v for k, v in cols.items() if k != OBS_SEMANTIC_STACK})


def test_sector_minima():
    lidar = torch.arange(72, dtype=torch.float32).flip(0).reshape(1, 72)
    minima = sector_minima(lidar, 36)
    assert minima.shape == (1, 36) and minima[0, 0] == 70.0 and minima[0, -1] == 0.0


def control_columns():
    return {
        OBS_LIDAR: torch.rand(5, 72) * 10,
        OBS_GOAL: torch.tensor([[math.pi, 2.0]] * 5),
        ACTION: torch.tensor([[1.0, 1.5], [0.0, -1.5], [0.5, 0.0], [2.0, 9.0], [0.25, 0.75]]),
    }


def test_pfeiffer_targets_and_actions_use_the_robot_limits():
    config = PfeifferConfig(max_speed_mps=1.0, max_reverse_speed_mps=0.0, max_yaw_rate_radps=1.5)
    cols = control_columns()
    policy = make_policy("pfeiffer", config, compute_stats("pfeiffer", config, cols))
    targets = policy.processor.targets(cols)
    expected = torch.tensor([[1, 1], [-1, -1], [0, 0], [1, 1], [-0.5, 0.5]])
    torch.testing.assert_close(targets, expected)  # commands beyond the limits saturate
    (features,) = policy.processor.inputs(cols)
    assert features.shape == (5, 38) and torch.allclose(features[:, -1], torch.ones(5))
    actions = policy.processor.postprocess(torch.tensor([[1.0, -1.0], [-1.0, 1.0]]))
    torch.testing.assert_close(actions, torch.tensor([[1.0, -1.5], [0.0, 1.5]]))
    out = policy.predict(cols)
    assert out.shape == (5, 2)
    assert (out[:, 0] >= 0).all() and (out[:, 0] <= 1).all() and (out[:, 1].abs() <= 1.5).all()


def test_bojarski_input_is_centred_ahead_and_output_clipped():
    config = default_config("bojarski")
    lidar = torch.zeros(1, 2, 72)
    lidar[0, 0, 0] = 5.0  # beam 0 = dead ahead
    cols = {OBS_LIDAR_STACK: lidar, OBS_SEMANTIC_STACK: torch.zeros(1, 2, 72)}
    stats = {OBS_LIDAR_STACK: {"mean": [0.0], "std": [1.0]}}
    policy = make_policy("bojarski", config, stats)
    (x,) = policy.processor.inputs(cols)
    assert x.shape == (1, 4, 72) and x[0, 0, 36] == 5.0 and x[0, 0].sum() == 5.0
    actions = policy.processor.postprocess(torch.tensor([[3.0, -3.0]]))
    torch.testing.assert_close(actions, torch.tensor([[1.0, -1.5]]))


def test_params_set_the_robot_limits():
    from bcnav_pipeline.config import Params

    params = Params()
    params.sim.robot.max_speed_mps = 0.7
    assert default_config("pfeiffer", params).max_speed_mps == 0.7
    assert default_config("bojarski", params).max_yaw_rate_radps == params.sim.robot.max_yaw_rate_radps
    assert default_config("bc", params).num_classes == params.actions.num_waypoints
