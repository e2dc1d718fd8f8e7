"""Policy.eval_forward: the model's eval-mode output, whatever the modules' modes, which it leaves alone."""

from __future__ import annotations

import copy

import pytest
import torch
from torch import nn

from bcnav_pipeline.constants import OBS_LIDAR_STACK
from bcnav_pipeline.policies import default_config, make_policy
from bcnav_pipeline.policies.model_base import PolicyModel
from bcnav_pipeline.policies.policy import Policy

INPUT_SHAPES = {
    "bc": [(2, 72), (2, 72), (2, 20), (2,)],
    "bojarski": [(4, 72)],
    "pfeiffer": [(38,)],
}


def _inputs(method: str, batch: int, seed: int) -> list[torch.Tensor]:
    g = torch.Generator().manual_seed(seed)
    return [torch.randn(batch, *shape, generator=g) for shape in INPUT_SHAPES[method]]


def _eager_eval(policy: Policy, inputs: list[torch.Tensor]) -> torch.Tensor:
    model = copy.deepcopy(policy.model).eval()
    with torch.no_grad():
        return model(*inputs)


@pytest.mark.parametrize("method", sorted(INPUT_SHAPES))
def test_eval_forward_is_the_eval_mode_model_and_leaves_modes_alone(method):
    torch.manual_seed(0)
    policy = make_policy(method, default_config(method), stats={})
    policy.train()  # bc has dropout: eval_forward must not apply it, nor switch modes
    for seed, batch in enumerate((1, 1, 5, 64)):
        inputs = _inputs(method, batch, seed)
        with torch.no_grad():
            out = policy.eval_forward(*inputs)
        expected = _eager_eval(policy, inputs)
        assert out.shape == expected.shape and torch.equal(out, expected)
    assert all(m.training for m in policy.modules())


def test_eval_forward_sees_in_place_weight_updates():
    torch.manual_seed(0)
    policy = make_policy("pfeiffer", default_config("pfeiffer"), stats={})
    policy.eval()
    inputs = _inputs("pfeiffer", 3, 0)
    before = policy.eval_forward(*inputs).detach()
    with torch.no_grad():
        for p in policy.model.parameters():
            p.mul_(0.5)
        after = policy.eval_forward(*inputs)
        assert torch.equal(after, policy.model(*inputs)) and not torch.equal(after, before)


class _Branchy(PolicyModel):
    """Data-dependent control flow and dropout (must be off)."""

    def __init__(self) -> None:
        super().__init__()
        self.linear = nn.Linear(3, 2)
        self.drop = nn.Dropout(0.9)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = self.drop(self.linear(x))
        return y if float(x.sum()) > 0 else -y


def test_any_model_runs_in_eval_mode():
    torch.manual_seed(0)
    model = _Branchy()
    policy = Policy("custom", default_config("pfeiffer"), model, processor=None)
    policy.train()
    x = torch.ones(4, 3)
    with torch.no_grad():
        outs = [policy.eval_forward(x) for _ in range(3)]
        expected = copy.deepcopy(model).eval()(x)
    assert all(torch.equal(o, expected) for o in outs)  # no dropout mask
    assert all(m.training for m in policy.modules())  # the caller's modes restored


def test_a_policy_copy_gives_the_same_outputs():
    torch.manual_seed(0)
    policy = make_policy("bc", default_config("bc"), stats={})
    policy.eval_forward(*_inputs("bc", 1, 0))
    clone = copy.deepcopy(policy)
    inputs = _inputs("bc", 2, 1)
    with torch.no_grad():
        assert torch.equal(clone.eval_forward(*inputs), policy.eval_forward(*inputs))


def test_processor_stats_tensors_follow_reassigned_stats():
    config = default_config("bojarski")
    policy = make_policy("bojarski", config, {OBS_LIDAR_STACK: {"mean": [1.0], "std": [2.0]}})
    processor = policy.processor
    x = torch.full((1, 2, 72), 5.0)
    assert torch.equal(processor.standardise(x, OBS_LIDAR_STACK), torch.full((1, 2, 72), 2.0))
    processor.stats = {OBS_LIDAR_STACK: {"mean": [0.0], "std": [0.5]}}
    assert torch.equal(processor.standardise(x, OBS_LIDAR_STACK), torch.full((1, 2, 72), 10.0))
    assert policy.stats is processor.stats
