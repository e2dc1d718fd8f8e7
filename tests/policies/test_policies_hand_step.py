"""The bc hand-written training step: the loss, output and gradients autograd gives (through the
oracle in ``tests/oracles/bc_training_step.py``), the same RNG draws, and a ``fit`` that tracks
autograd's."""

from __future__ import annotations

import pytest
import torch

from bcnav_pipeline.benchmarks.synthetic_data import decision_episodes
from bcnav_pipeline.policies import compute_stats, default_config, make_policy
from bcnav_pipeline.policies.bc import hand_step_bc
from bcnav_pipeline.policies.bc.configuration_bc import BCConfig
from bcnav_pipeline.policies.bc.modeling_bc import BCModel
from bcnav_pipeline.training import LoopSettings, table_from_frames
from bcnav_pipeline.training.loop import fit
from bcnav_pipeline.training.run_one import prepare_table
from oracles.bc_training_step import autograd_step, with_hand_step_dropout

B = 9


def random_batch(batch: int = B, seed: int = 0, stack: int = 2):
    """bc inputs and targets drawn at random (normal lidar/goal, 0/1 semantics)."""
    g = torch.Generator().manual_seed(seed)
    inputs = (
        torch.randn(batch, stack, 72, generator=g),
        (torch.rand(batch, stack, 72, generator=g) > 0.7).float(),
        torch.rand(batch, stack, 20, generator=g),
        torch.randn(batch, stack, generator=g),
    )
    return inputs, torch.randint(0, 9, (batch,), generator=g)


def assert_matches_autograd(model, inputs, target, seed=5):
    """The hand step's loss, output, gradients and RNG use equal autograd's (float32 rounding)."""
    model.train()
    reference = with_hand_step_dropout(model)
    torch.manual_seed(seed)
    loss, output, grads = autograd_step(reference, inputs, target)
    rng_after = torch.get_rng_state()
    torch.manual_seed(seed)
    step = model.hand_step()
    assert step is not None
    hand_loss, hand_output = step(*inputs, target)
    assert torch.equal(torch.get_rng_state(), rng_after)  # same draws, in the same amount
    torch.testing.assert_close(hand_loss, loss, rtol=1e-5, atol=1e-6)
    torch.testing.assert_close(hand_output, output, rtol=1e-5, atol=1e-6)
    names = [name for name, _ in model.named_parameters()]
    for name, param, grad in zip(names, model.parameters(), grads):
        assert param.grad is not None and param.grad.shape == param.shape, name
        assert param.grad.is_contiguous(), name  # as backward leaves it (fused Adam needs it)
        scale = float(grad.abs().max())
        assert scale > 0, name
        torch.testing.assert_close(param.grad, grad, rtol=1e-4, atol=1e-5 * scale, msg=name)
    assert {id(p) for p in step.params} == {id(p) for p in model.parameters()}


@pytest.mark.parametrize("dropout", [0.5, 0.3, 0.0])
@pytest.mark.parametrize("batch", [B, 4])
def test_bc_hand_step_matches_autograd(dropout, batch):
    torch.manual_seed(1)
    model = BCModel(BCConfig(dropout=dropout))
    inputs, target = random_batch(batch)
    assert_matches_autograd(model, inputs, target)


@pytest.mark.parametrize("stack", [2, 3])
def test_bc_hand_step_covers_joint_channels(stack):
    torch.manual_seed(4)
    model = BCModel(BCConfig(joint_channels=True, stack_size=stack, kernel_size=3 if stack == 3 else 5))
    assert model.conv.groups == 1
    inputs, target = random_batch(seed=6, stack=stack)
    assert_matches_autograd(model, inputs, target)


def test_bc_hand_step_covers_other_kernel_and_stack_sizes():
    torch.manual_seed(2)
    model = BCModel(BCConfig(kernel_size=3, stack_size=3, conv_units=8))
    inputs, target = random_batch(seed=3, stack=3)
    assert_matches_autograd(model, inputs, target)


@pytest.mark.parametrize("joint_channels", [True, False])
def test_bc_hand_step_covers_the_dense_hidden_layer(joint_channels):
    torch.manual_seed(7)
    model = BCModel(BCConfig(joint_channels=joint_channels, hidden_units=16))
    inputs, target = random_batch(seed=8)
    assert len(list(model.parameters())) == 6
    assert_matches_autograd(model, inputs, target)


def test_bc_variants_the_hand_step_does_not_cover_train_with_autograd():
    assert BCModel(BCConfig(pool_size=3)).hand_step() is None
    assert BCModel(BCConfig(hidden_units=16)).hand_step() is not None
    assert BCModel(BCConfig()).hand_step() is not None


@pytest.mark.parametrize("method", ["bojarski", "pfeiffer"])
def test_baselines_train_with_autograd(method):
    assert make_policy(method, default_config(method), stats={}).hand_step() is None


@pytest.mark.parametrize("p", [0.5, 0.2])
def test_dropout_multiplier_keeps_each_unit_with_probability_one_minus_p(p):
    torch.manual_seed(0)
    out = hand_step_bc.dropout_multiplier((3, 100, 101), p)
    assert set(out.unique().tolist()) == {0.0, 1.0 / (1.0 - p)}
    assert abs(float((out == 0).float().mean()) - p) < 0.01
    assert torch.equal(hand_step_bc.dropout_multiplier((4, 5), 0.0), torch.ones(4, 5))


def test_dropout_multiplier_has_no_pattern_along_the_bits_of_a_word():
    torch.manual_seed(0)
    masks = torch.stack([hand_step_bc.dropout_multiplier((62 * 50,), 0.5) for _ in range(40)])
    per_bit = (masks.view(40, 50, 62) > 0).float().mean(dim=(0, 1))
    assert per_bit.min() > 0.4 and per_bit.max() < 0.6


def _training_data():
    table = table_from_frames(decision_episodes(4, 12, seed=2))
    config = default_config("bc")
    table = prepare_table("bc", config, table)
    torch.manual_seed(0)
    policy = make_policy("bc", config, compute_stats("bc", config, table.columns))
    return policy, policy.processor.inputs(table.columns), policy.processor.targets(table.columns)


def test_fit_with_the_hand_step_tracks_fit_with_autograd():
    weights = []
    for hand in (True, False):
        policy, inputs, targets = _training_data()
        with_hand_step_dropout(policy.model)
        records = fit(policy, (inputs, targets), LoopSettings(epochs=2, seed=1), use_hand_step=hand)
        weights.append(({k: v.clone() for k, v in policy.model.state_dict().items()}, records))
    (hand_weights, hand_records), (auto_weights, auto_records) = weights
    for key in auto_weights:
        torch.testing.assert_close(hand_weights[key], auto_weights[key], rtol=1e-4, atol=1e-5, msg=key)
    for a, b in zip(hand_records, auto_records):
        assert a.samples == b.samples
        assert a.train_loss == pytest.approx(b.train_loss, rel=1e-4)
