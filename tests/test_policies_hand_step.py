"""Hand-written training steps: the loss, output and gradients autograd gives, the same RNG draws."""

from __future__ import annotations

import pytest
import torch

from bcnav_pipeline.benchmarks.synthetic_data import control_episodes, decision_episodes
from bcnav_pipeline.policies import compute_stats, default_config, make_policy
from bcnav_pipeline.policies.bc.configuration_bc import BCConfig
from bcnav_pipeline.policies.bc.modeling_bc import BCModel
from bcnav_pipeline.policies.hand_step import conv1d_columns, conv1d_input_grad
from bcnav_pipeline.policies.layers import FastDropout, dropout_scale
from bcnav_pipeline.training import LoopSettings, table_from_frames
from bcnav_pipeline.training.loop import fit
from bcnav_pipeline.training.run_one import prepare_table

B = 9


def random_batch(method: str, batch: int = B, seed: int = 0) -> tuple[tuple[torch.Tensor, ...], torch.Tensor]:
    """Model inputs and targets of ``method`` drawn at random (normal lidar/goal, 0/1 semantics)."""
    g = torch.Generator().manual_seed(seed)
    if method == "bc":
        inputs = (
            torch.randn(batch, 2, 72, generator=g),
            (torch.rand(batch, 2, 72, generator=g) > 0.7).float(),
            torch.rand(batch, 2, 20, generator=g),
            torch.randn(batch, 2, generator=g),
        )
        return inputs, torch.randint(0, 9, (batch,), generator=g)
    if method == "bojarski":
        perception = torch.cat(
            (torch.randn(batch, 2, 72, generator=g), (torch.rand(batch, 2, 72, generator=g) > 0.7).float()), 1
        )
        return (perception,), torch.rand(batch, 2, generator=g) * 2 - 1
    return (torch.randn(batch, 38, generator=g),), torch.rand(batch, 2, generator=g) * 2 - 1


def autograd_step(model, inputs, target):
    output = model(*inputs)
    loss = model.loss(output, target)
    return loss.detach(), output.detach(), torch.autograd.grad(loss, list(model.parameters()))


def assert_matches_autograd(model, inputs, target, seed=5):
    """The hand step's loss, output, gradients and RNG use equal autograd's (float32 rounding)."""
    model.train()
    torch.manual_seed(seed)
    loss, output, grads = autograd_step(model, inputs, target)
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
        scale = float(grad.abs().max())
        assert scale > 0, name
        torch.testing.assert_close(param.grad, grad, rtol=1e-4, atol=1e-5 * scale, msg=name)
    assert {id(p) for p in step.params} == {id(p) for p in model.parameters()}


@pytest.mark.parametrize("dropout", [0.5, 0.3, 0.0])
@pytest.mark.parametrize("batch", [B, 4])
def test_bc_hand_step_matches_autograd(dropout, batch):
    torch.manual_seed(1)
    model = BCModel(BCConfig(dropout=dropout))
    inputs, target = random_batch("bc", batch)
    assert_matches_autograd(model, inputs, target)


def test_bc_hand_step_covers_other_kernel_and_stack_sizes():
    torch.manual_seed(2)
    model = BCModel(BCConfig(kernel_size=3, stack_size=3, conv_units=8))
    g = torch.Generator().manual_seed(3)
    inputs = (
        torch.randn(B, 3, 72, generator=g),
        torch.rand(B, 3, 72, generator=g),
        torch.rand(B, 3, 20, generator=g),
        torch.randn(B, 3, generator=g),
    )
    assert_matches_autograd(model, inputs, torch.randint(0, 9, (B,), generator=g))


def test_bc_without_a_pool_of_two_trains_with_autograd():
    assert BCModel(BCConfig(pool_size=3)).hand_step() is None
    assert BCModel(BCConfig()).hand_step() is not None


@pytest.mark.parametrize("method", ["bojarski", "pfeiffer"])
def test_baseline_hand_steps_match_autograd(method):
    torch.manual_seed(4)
    policy = make_policy(method, default_config(method), stats={})
    inputs, target = random_batch(method)
    assert_matches_autograd(policy.model, inputs, target)


def test_dropout_scale_is_fast_dropouts_multiplier():
    x = torch.randn(9, 128, 36)
    for p in (0.5, 0.2):
        torch.manual_seed(7)
        expected = FastDropout(p).train()(x)
        torch.manual_seed(7)
        assert torch.equal(x * dropout_scale(x.shape, p, x.dtype), expected)


def test_conv1d_columns_and_their_adjoint():
    x = torch.randn(3, 17, 4, requires_grad=True)
    weight = torch.randn(5, 4, 3)
    columns = conv1d_columns(x, 3, 2)
    reference = torch.nn.functional.conv1d(x.transpose(1, 2), weight, stride=2)
    torch.testing.assert_close((columns @ weight.flatten(1).t()).view(3, -1, 5).transpose(1, 2), reference)
    grad_columns = torch.randn(columns.shape)
    (expected,) = torch.autograd.grad(columns, x, grad_columns)
    torch.testing.assert_close(conv1d_input_grad(grad_columns, 3, 17, 4, 3, 2), expected)


def _training_data(method: str):
    if method == "bc":
        table = table_from_frames(decision_episodes(4, 12, seed=2))
    else:
        table = table_from_frames(control_episodes(3, 15, seed=2))
    config = default_config(method)
    table = prepare_table(method, config, table)
    torch.manual_seed(0)
    policy = make_policy(method, config, compute_stats(method, config, table.columns))
    return policy, policy.processor.inputs(table.columns), policy.processor.targets(table.columns)


@pytest.mark.parametrize("method", ["bc", "bojarski", "pfeiffer"])
def test_fit_with_hand_steps_tracks_fit_with_autograd(method):
    weights = []
    for hand in (True, False):
        policy, inputs, targets = _training_data(method)
        records = fit(policy, (inputs, targets), LoopSettings(epochs=2, seed=1), use_hand_step=hand)
        weights.append(({k: v.clone() for k, v in policy.model.state_dict().items()}, records))
    (hand_weights, hand_records), (auto_weights, auto_records) = weights
    for key in auto_weights:
        torch.testing.assert_close(hand_weights[key], auto_weights[key], rtol=1e-4, atol=1e-5, msg=key)
    for a, b in zip(hand_records, auto_records):
        assert a.samples == b.samples
        assert a.train_loss == pytest.approx(b.train_loss, rel=1e-4)
