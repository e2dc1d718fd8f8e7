"""The 1-D PilotNet's training step by hand (see :mod:`bcnav_pipeline.policies.hand_step`).

Convolutions run on channels-last activations ``(B, L, C)``: each is one unfold copy into
patches ``(B * L_out, C * kernel)`` and one matrix product, ReLU after each (kept for the
backward); then the channel-major flatten, the dense stack and the MSE loss. Backward: the
dense products, ReLU masks from the kept outputs, per convolution the weight and patch products
and the patches' gradients summed back onto the input positions (none into the model input).
Torch's generic ``Conv1d`` kernels cost ~70-100 us per call at these sizes; a matrix product
of the same patches costs a few.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import torch
from torch import nn
from torch.nn import functional

from bcnav_pipeline.policies.hand_step import conv1d_columns, conv1d_input_grad, set_grads

if TYPE_CHECKING:
    from bcnav_pipeline.policies.bojarski.modeling_bojarski import BojarskiModel

_relu_grad = torch.ops.aten.threshold_backward


class BojarskiHandStep:
    """``step(perception, target) -> (loss, output)``; sets the grads."""

    def __init__(self, model: BojarskiModel) -> None:
        self.convs = [m for m in model.convs if isinstance(m, nn.Conv1d)]
        self.dense = [m for m in model.dense if isinstance(m, nn.Linear)]
        self.params = [p for layer in (*self.convs, *self.dense) for p in (layer.weight, layer.bias)]
        # Views of the weights as matrices (the optimizer updates the weights in place).
        self.conv_matrices = [conv.weight.detach().flatten(1) for conv in self.convs]
        self.dense_matrices = [layer.weight.detach() for layer in self.dense]

    def __call__(self, perception: torch.Tensor, target: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        with torch.no_grad():
            batch = len(perception)
            x = perception.transpose(1, 2)  # (B, L, C), a view
            inputs, columns, outputs = [], [], []
            for conv, matrix in zip(self.convs, self.conv_matrices, strict=True):
                inputs.append(x)
                columns.append(conv1d_columns(x, conv.kernel_size[0], conv.stride[0]))
                y = torch.relu(torch.addmm(conv.bias, columns[-1], matrix.t()))
                outputs.append(y)
                x = y.view(batch, -1, conv.out_channels)
            flat = x.transpose(1, 2).reshape(batch, -1)  # channel-major, as nn.Flatten
            hidden = [flat]
            for layer, matrix in zip(self.dense, self.dense_matrices, strict=True):
                y = torch.addmm(layer.bias, hidden[-1], matrix.t())
                hidden.append(torch.relu(y) if layer is not self.dense[-1] else y)
            output = hidden[-1]
            loss = functional.mse_loss(output, target)
            grad = (output - target).mul_(2.0 / output.numel())
            dense_grads = self._dense_backward(grad, hidden)
            grad_flat = dense_grads.pop()
            grad_x = grad_flat.view(batch, x.shape[2], x.shape[1]).transpose(1, 2)
            conv_grads = self._conv_backward(grad_x, inputs, columns, outputs)
        set_grads(self.params, [*conv_grads, *dense_grads])
        return loss, output

    def _dense_backward(self, grad: torch.Tensor, hidden: list[torch.Tensor]) -> list[torch.Tensor]:
        """Weight and bias gradients of the dense stack, then the gradient of its input."""
        grads: list[torch.Tensor] = []
        for index in range(len(self.dense) - 1, -1, -1):
            layer = self.dense[index]
            if layer is not self.dense[-1]:
                grad = _relu_grad(grad, hidden[index + 1], 0)
            grads[:0] = [grad.t() @ hidden[index], grad.sum(0)]
            grad = grad @ self.dense_matrices[index]
        return [*grads, grad]

    def _conv_backward(
        self,
        grad_x: torch.Tensor,
        inputs: list[torch.Tensor],
        columns: list[torch.Tensor],
        outputs: list[torch.Tensor],
    ) -> list[torch.Tensor]:
        """Weight and bias gradients of the convolutions from the gradient of the last output."""
        grads: list[torch.Tensor] = []
        for index in range(len(self.convs) - 1, -1, -1):
            conv = self.convs[index]
            grad = _relu_grad(grad_x.reshape(outputs[index].shape), outputs[index], 0)
            grads[:0] = [(grad.t() @ columns[index]).view_as(conv.weight), grad.sum(0)]
            if index:
                batch, length, channels = inputs[index].shape
                grad_x = conv1d_input_grad(
                    grad @ self.conv_matrices[index], batch, length, channels, conv.kernel_size[0], conv.stride[0]
                )
        return grads


def supports(model: BojarskiModel) -> bool:
    """Whether :class:`BojarskiHandStep` covers ``model``: unpadded convolutions with ReLU, a
    flatten, dense layers with ReLU between them."""
    convs = list(model.convs)
    conv_ok = all(
        isinstance(a, nn.Conv1d) and a.padding == (0,) and a.groups == 1 and a.dilation == (1,)
        and isinstance(b, nn.ReLU)
        for a, b in zip(convs[0:-1:2], convs[1:-1:2], strict=True)
    ) and isinstance(convs[-1], nn.Flatten)
    dense = list(model.dense)
    dense_ok = isinstance(dense[-1], nn.Linear) and all(
        isinstance(a, nn.Linear) and isinstance(b, nn.ReLU) for a, b in zip(dense[0:-1:2], dense[1:-1:2], strict=True)
    )
    return conv_ok and dense_ok
