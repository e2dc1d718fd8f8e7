"""policies/bc/eval_kernel_bc: the compiled one-state forward of bc gives the torch model's
logits to float32 rounding and the same waypoint class, standardisation included; the
evaluation chooser uses it; it is a snapshot of the weights; bad shapes fail clearly."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from bcnav_pipeline.config import ActionParams
from bcnav_pipeline.constants import OBS_DISTANCE_STACK, OBS_LIDAR_STACK
from bcnav_pipeline.evaluation.controllers import PolicyChooser, stacked_columns
from bcnav_pipeline.features import State, StateStack
from bcnav_pipeline.policies import default_config, make_policy
from bcnav_pipeline.policies.bc import eval_kernel_bc

STATS = {OBS_LIDAR_STACK: {"mean": [4.2], "std": [2.7]},
         OBS_DISTANCE_STACK: {"mean": [6.5], "std": [3.1]}}


def _policy(seed: int = 0, **config):
    torch.manual_seed(seed)
    policy = make_policy("bc", dataclasses.replace(default_config("bc"), **config), stats=STATS)
    with torch.no_grad():  # livelier weights than the default init: logits far from ties
        for p in policy.model.parameters():
            p.mul_(3.0)
    return policy.eval()


def _states(n: int, seed: int):
    rng = np.random.default_rng(seed)
    stack = StateStack(2)
    for _ in range(n):
        lidar = rng.uniform(0.0, 10.0, 72).astype(np.float32)
        semantic = (rng.uniform(0.0, 1.0, 72) > 0.8).astype(np.float32)
        yield stack.push(State(lidar, semantic, float(rng.uniform(-3.1, 3.1)),
                               float(rng.uniform(0.0, 25.0))))


def _torch_logits(policy, stacked) -> np.ndarray:
    with torch.no_grad():
        out = policy.model(*policy.processor.inputs(stacked_columns(stacked)))
    return out.reshape(-1).numpy()


@pytest.mark.parametrize(("joint_channels", "hidden_units"), [(False, 0), (True, 0), (True, 64),
                                                            (False, 16)])
def test_logits_and_class_match_the_torch_model(joint_channels, hidden_units):
    policy = _policy(joint_channels=joint_channels, hidden_units=hidden_units)
    kernel = policy.eval_kernel()
    assert isinstance(kernel, eval_kernel_bc.BCEvalKernel)
    agreed = 0
    for stacked in _states(400, seed=1):
        expected = _torch_logits(policy, stacked)
        got = kernel.logits(stacked.f_l, stacked.f_c, stacked.f_B, stacked.f_D)
        assert got.shape == (9,) and got.dtype == np.float32
        np.testing.assert_allclose(got, expected, rtol=1e-5, atol=1e-5 * np.abs(expected).max())
        top2 = np.sort(expected)[-2:]
        if top2[1] - top2[0] > 1e-4:  # not a float32 tie
            assert int(np.argmax(got)) == int(np.argmax(expected))
            agreed += 1
    assert agreed > 390


def test_chooser_scores_with_the_kernel_and_equals_the_torch_path():
    policy = _policy(seed=2)
    chooser = PolicyChooser(policy, stack=None, actions=ActionParams())
    assert chooser.compiled
    torch_chooser = PolicyChooser(policy, stack=None, actions=ActionParams(), compiled=False)
    assert not torch_chooser.compiled
    for stacked in _states(50, seed=3):
        np.testing.assert_allclose(chooser.scores(stacked), torch_chooser.scores(stacked),
                                   rtol=1e-5, atol=1e-4)
        assert chooser.choose(stacked, np.zeros(3), np.ones(2)) == \
            torch_chooser.choose(stacked, np.zeros(3), np.ones(2))


def test_kernel_is_a_snapshot_of_the_weights():
    policy = _policy(seed=4)
    kernel = policy.eval_kernel()
    stacked = next(_states(1, seed=5))
    before = kernel.logits(stacked.f_l, stacked.f_c, stacked.f_B, stacked.f_D).copy()
    with torch.no_grad():
        policy.model.head.bias.add_(1.0)
    after = kernel.logits(stacked.f_l, stacked.f_c, stacked.f_B, stacked.f_D)
    np.testing.assert_array_equal(before, after)
    fresh = policy.eval_kernel().logits(stacked.f_l, stacked.f_c, stacked.f_B, stacked.f_D)
    np.testing.assert_allclose(fresh, before + 1.0, rtol=1e-5, atol=1e-5)


def test_wrong_shapes_and_non_scalar_stats_fail_clearly():
    policy = _policy()
    kernel = policy.eval_kernel()
    stacked = next(_states(1, seed=6))
    with pytest.raises(ValueError, match=r"expected lidar and semantic stacks of shape \(2, 72\)"):
        kernel.logits(stacked.f_l[:, :70], stacked.f_c, stacked.f_B, stacked.f_D)
    policy.processor.stats = {**STATS, OBS_LIDAR_STACK: {"mean": [1.0, 2.0], "std": [1.0, 1.0]}}
    with pytest.raises(ValueError, match="stat 'observation.lidar_stack' mean: expected one value"):
        policy.eval_kernel()


def test_the_baselines_have_no_kernel():
    for method in ("bojarski", "pfeiffer"):
        assert make_policy(method, default_config(method), stats={}).eval_kernel() is None


def test_push_and_choose_is_push_then_the_kernels_argmax():
    """One compiled call leaves the stack as StateStack.push leaves it and returns the class
    of the pushed stack's logits; the rollout uses it for bc (not for bc_masked)."""
    policy = _policy(seed=3)
    kernel = policy.eval_kernel()
    pushed, fused = StateStack(2), StateStack(2)
    rng = np.random.default_rng(8)
    for _ in range(60):
        lidar = rng.uniform(0.0, 10.0, 72).astype(np.float32)
        semantic = (rng.uniform(0.0, 1.0, 72) > 0.8).astype(np.float32)
        bearing, distance = float(rng.uniform(-3.2, 3.2)), float(rng.uniform(0.0, 25.0))
        stacked = pushed.push(State(lidar, semantic, bearing, distance))
        expected = int(np.argmax(kernel.logits(stacked.f_l, stacked.f_c, stacked.f_B,
                                               stacked.f_D)))
        assert kernel.push_and_choose(fused, lidar, semantic, bearing, distance) == expected
        now = fused.current()
        for name in ("f_l", "f_c", "f_B", "f_D"):
            assert getattr(now, name).tobytes() == getattr(stacked, name).tobytes()
    with pytest.raises(ValueError, match=r"lidar and semantic of shape \(72,\)"):
        kernel.push_and_choose(fused, np.zeros(10, np.float32), semantic, 0.0, 1.0)
    chooser = PolicyChooser(policy, stack=None, actions=ActionParams())
    masked = PolicyChooser(policy, stack=None, actions=ActionParams(), masked=True)
    assert chooser.pushes_and_chooses and not masked.pushes_and_chooses
