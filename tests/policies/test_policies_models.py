"""Every layer's output shape and every model's parameter count, against hand computations."""

from __future__ import annotations

import pytest
import torch

from bcnav_pipeline.policies import default_config, make_policy
from bcnav_pipeline.policies.bc.configuration_bc import BCConfig, BCSeparateConfig
from bcnav_pipeline.policies.bc.modeling_bc import BCModel
from bcnav_pipeline.policies.bojarski.configuration_bojarski import BojarskiConfig
from bcnav_pipeline.policies.bojarski.modeling_bojarski import BojarskiModel
from bcnav_pipeline.policies.pfeiffer.configuration_pfeiffer import PfeifferConfig
from bcnav_pipeline.policies.pfeiffer.modeling_pfeiffer import PfeifferModel

B = 9  # the paper's batch size


def n_params(module: torch.nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())


def test_bc_layer_shapes():
    model = BCModel(BCConfig()).eval()
    lidar, semantic = torch.rand(B, 2, 72), torch.rand(B, 2, 72)
    x = torch.cat((lidar, semantic), dim=1)
    assert x.shape == (B, 4, 72)  # lidar stack (m=2) + semantic stack (m=2) as channels
    conv = model.conv(x)
    assert model.conv.groups == 1  # one convolution over both features (joint channels)
    assert conv.shape == (B, 64, 72)  # 64 units, circular padding keeps 72
    pooled = model.pool(conv)
    assert pooled.shape == (B, 64, 36)  # max pool 2
    relu = model.relu(pooled)
    assert relu.shape == (B, 64, 36)
    assert model.dropout(relu).shape == (B, 64, 36)
    flat = model.flatten(relu)
    assert flat.shape == (B, 2304)  # 64 * 36
    assert model.branches(lidar, semantic).shape == (B, 2304)
    # + stacked bearing 2 x 20 + stacked distance 2
    assert BCModel.feature_size(BCConfig()) == 2304 + 40 + 2 == 2346
    out = model(lidar, semantic, torch.rand(B, 2, 20), torch.rand(B, 2))
    assert out.shape == (B, 9)


def test_bc_separate_layer_shapes():
    model = BCModel(BCSeparateConfig()).eval()
    lidar, semantic = torch.rand(B, 2, 72), torch.rand(B, 2, 72)
    assert model.conv.groups == 2
    assert model.conv(torch.cat((lidar, semantic), dim=1)).shape == (B, 128, 72)  # 2 branches x 64
    assert model.branches(lidar, semantic).shape == (B, 4608)  # 2 * 64 * 36
    assert BCModel.feature_size(BCSeparateConfig()) == 4608 + 40 + 2 == 4650
    assert model(lidar, semantic, torch.rand(B, 2, 20), torch.rand(B, 2)).shape == (B, 9)


def test_bc_parameter_count():
    model = BCModel(BCConfig())
    # Conv1d(4 -> 64, k=5): 64 * 4 * 5 weights + 64 biases
    conv = 64 * 4 * 5 + 64
    assert n_params(model.conv) == conv == 1344
    # dense: 2346 inputs -> 9 classes
    head = 2346 * 9 + 9
    assert n_params(model.head) == head == 21123
    assert n_params(model) == conv + head == 22467


def test_bc_separate_parameter_count():
    model = BCModel(BCSeparateConfig())
    # per branch: Conv1d(2 -> 64, k=5): 64 * 2 * 5 weights + 64 biases = 704 (grouped: 2 x 704)
    conv = 2 * (64 * 2 * 5 + 64)
    assert n_params(model.conv) == conv == 1408
    # dense: 4650 inputs -> 9 classes
    head = 4650 * 9 + 9
    assert n_params(model.head) == head == 41859
    assert n_params(model) == conv + head == 43267


def test_bc_joint_units_see_lidar_and_semantics():
    model = BCModel(BCConfig(dropout=0.0)).eval()
    lidar, semantic = torch.rand(3, 2, 72), torch.rand(3, 2, 72)
    w, b = model.conv.weight, model.conv.bias
    y = torch.nn.functional.conv1d(torch.nn.functional.pad(torch.cat((lidar, semantic), dim=1), (2, 2),
                                                           mode="circular"), w, b)
    expected = torch.nn.functional.max_pool1d(torch.relu(y), 2).flatten(1)
    a = model.branches(lidar, semantic)
    torch.testing.assert_close(a, expected, rtol=0, atol=1e-6)
    assert not torch.allclose(a, model.branches(torch.rand(3, 2, 72), semantic))
    assert not torch.allclose(a, model.branches(lidar, torch.rand(3, 2, 72)))


def test_bc_grouped_conv_equals_two_separate_branches():
    model = BCModel(BCSeparateConfig(dropout=0.0)).eval()
    lidar, semantic = torch.rand(3, 2, 72), torch.rand(3, 2, 72)
    w, b = model.conv.weight, model.conv.bias

    def branch(x, weight, bias):
        y = torch.nn.functional.conv1d(torch.nn.functional.pad(x, (2, 2), mode="circular"), weight, bias)
        return torch.nn.functional.max_pool1d(torch.relu(y), 2).flatten(1)

    expected = torch.cat((branch(lidar, w[:64], b[:64]), branch(semantic, w[64:], b[64:])), dim=1)
    torch.testing.assert_close(model.branches(lidar, semantic), expected, rtol=0, atol=1e-6)


def test_bc_separate_semantic_branch_ignores_lidar():
    model = BCModel(BCSeparateConfig(dropout=0.0)).eval()
    semantic = torch.rand(2, 2, 72)
    a = model.branches(torch.zeros(2, 2, 72), semantic)
    b = model.branches(torch.rand(2, 2, 72), semantic)
    torch.testing.assert_close(a[:, 2304:], b[:, 2304:])  # semantic half unchanged
    assert not torch.allclose(a[:, :2304], b[:, :2304])


def test_bc_conv_is_circular():
    model = BCModel(BCConfig(dropout=0.0)).eval()
    x = torch.rand(1, 4, 72)
    rolled = model.conv(torch.roll(x, 5, dims=2))
    torch.testing.assert_close(rolled, torch.roll(model.conv(x), 5, dims=2), rtol=0, atol=1e-5)


def test_pfeiffer_layer_shapes_and_count():
    model = PfeifferModel(PfeifferConfig())
    x = torch.rand(B, 38)  # 36 sector minima + goal distance + goal angle
    shapes = []
    for layer in model.net:
        x = layer(x)
        shapes.append(tuple(x.shape))
    assert shapes == [(B, 1000), (B, 1000), (B, 300), (B, 300), (B, 100), (B, 100), (B, 2), (B, 2)]
    assert x.abs().max() <= 1.0  # tanh output
    expected = (38 * 1000 + 1000) + (1000 * 300 + 300) + (300 * 100 + 100) + (100 * 2 + 2)
    assert n_params(model) == expected == 369602


def test_bojarski_layer_shapes_and_count():
    model = BojarskiModel(BojarskiConfig())
    x = torch.rand(B, 4, 72)  # lidar stack (2) + semantic stack (2)
    conv_shapes = []
    for layer in model.convs:
        x = layer(x)
        conv_shapes.append(tuple(x.shape))
    # (72 - 5) // 2 + 1 = 34; (34 - 5) // 2 + 1 = 15; (15 - 5) // 2 + 1 = 6; 6 - 2 = 4; 4 - 2 = 2
    assert conv_shapes[0:10:2] == [(B, 24, 34), (B, 36, 15), (B, 48, 6), (B, 64, 4), (B, 64, 2)]
    assert conv_shapes[-1] == (B, 128)
    dense_shapes = []
    for layer in model.dense:
        x = layer(x)
        dense_shapes.append(tuple(x.shape))
    assert dense_shapes[0::2] == [(B, 100), (B, 50), (B, 10), (B, 2)]
    convs = (
        (24 * 4 * 5 + 24) + (36 * 24 * 5 + 36) + (48 * 36 * 5 + 48) + (64 * 48 * 3 + 64) + (64 * 64 * 3 + 64)
    )
    dense = (128 * 100 + 100) + (100 * 50 + 50) + (50 * 10 + 10) + (10 * 2 + 2)
    assert convs == 35180 and dense == 18482
    assert n_params(model) == convs + dense == 53662


@pytest.mark.parametrize(
    "config",
    [BojarskiConfig(), BojarskiConfig(stack_size=1, num_segments=40, conv_channels=(8, 6),
                                      kernel_sizes=(3, 4), strides=(3, 1), dense_sizes=(7,))],
)
def test_bojarski_forward_equals_its_conv1d_layers_with_the_same_gradients(config):
    torch.manual_seed(3)
    model = BojarskiModel(config)
    x = torch.randn(B, 2 * config.stack_size, config.num_segments)
    target = torch.randn(B, 2)
    outputs, grads = [], []
    for forward in (model, lambda x: model.dense(model.convs(x))):  # matrix products, nn.Conv1d
        model.zero_grad()
        output = forward(x)
        model.loss(output, target).backward()
        outputs.append(output.detach())
        grads.append([p.grad.clone() for p in model.parameters()])
    torch.testing.assert_close(*outputs, rtol=1e-5, atol=1e-6)
    for fast, reference in zip(*grads, strict=True):
        torch.testing.assert_close(fast, reference, rtol=1e-4, atol=1e-6)


@pytest.mark.parametrize(
    "method,count",
    [("bc", 22467), ("bc_human_only", 22467), ("bc_separate", 43267), ("bojarski", 53662),
     ("pfeiffer", 369602)],
)
def test_registered_methods_build_with_defaults(method, count):
    policy = make_policy(method, default_config(method), stats={})
    assert n_params(policy.model) == count


def test_config_rejects_bad_values_and_unknown_keys():
    from bcnav_pipeline.policies import PolicyConfigError

    with pytest.raises(ValueError, match="kernel_size must be odd"):
        BCConfig(kernel_size=4)
    with pytest.raises(ValueError, match="must divide num_segments"):
        BCConfig(pool_size=5)
    with pytest.raises(PolicyConfigError, match=r"unknown key\(s\) \['kernel'\]"):
        BCConfig.from_dict({"kernel": 3})
    assert PfeifferConfig.from_dict(PfeifferConfig().to_dict()) == PfeifferConfig()


def test_frames_stacked_and_optional_kernels_are_declared():
    assert BCConfig(stack_size=3).frames_stacked() == 3
    assert BojarskiConfig(stack_size=1).frames_stacked() == 1
    assert PfeifferConfig().frames_stacked() is None
    for method in ("bojarski", "pfeiffer"):
        policy = make_policy(method, default_config(method), stats={})
        assert policy.hand_step() is None and policy.eval_kernel() is None
    bc = make_policy("bc", default_config("bc"), stats={})
    assert bc.hand_step() is not None
