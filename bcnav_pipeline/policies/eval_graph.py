"""A model's eval-mode forward as one straight-line function, for per-tick inference.

Evaluation runs the small baseline models on one row every 0.1 s control tick. There, the
``nn.Module.__call__`` bookkeeping of each of the ~20 layers and the attribute look-ups of their
weights cost about as much as the arithmetic. :func:`flat_eval_forward` traces the model with
:mod:`torch.fx` *into* every layer (no leaf modules), so the graph is the very sequence of
functional ops (``conv1d``, ``linear``, ``relu``, ...) the eager forward runs, in the same order
and with the same arguments: its outputs are bit-identical. The weights become extra inputs
bound to the model's own parameter tensors, so in-place updates (optimizer steps,
``load_state_dict``) are seen; replacing a parameter object is not.

Tracing bakes the Python-level branches on ``self.training`` in: the model must be in eval mode
while tracing, and the graph is the eval-mode forward whatever the mode later. Tracing fails
loudly on data-dependent Python control flow; the caller then keeps the eager model.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import torch
from torch import fx, nn

EvalForward = Callable[..., Any]


def flat_eval_forward(model: nn.Module) -> EvalForward:
    """``model``'s forward with every layer inlined and its weights bound (see module doc).

    Raises whatever :mod:`torch.fx` raises when the model cannot be traced.
    """
    attributes = set(vars(model))
    try:
        graph = _InliningTracer().trace(model)
        bound = _lift_attributes(graph, model)
    finally:  # the tracer stores tensor constants it meets as attributes of the model
        for name in set(vars(model)) - attributes:
            delattr(model, name)
    if any(node.op == "call_module" for node in graph.nodes):
        raise TypeError("a layer was not inlined")
    graph.lint()
    forward = fx.GraphModule(nn.Module(), graph).forward

    def run(*inputs: Any) -> Any:
        return forward(*bound, *inputs)

    return run


def same_outputs(a: Any, b: Any) -> bool:
    """Identical model outputs (tensors, or tuples/lists of them): same dtype, shape and
    values, zeros of the same sign, NaN where the other has NaN."""
    if isinstance(a, (tuple, list)):
        return type(a) is type(b) and len(a) == len(b) and all(map(same_outputs, a, b))
    if not (isinstance(a, torch.Tensor) and isinstance(b, torch.Tensor)):
        return False
    if a.shape != b.shape or a.dtype != b.dtype:
        return False
    if not a.is_floating_point():
        return torch.equal(a, b)
    same = ((a == b) & (a.signbit() == b.signbit())) | (a.isnan() & b.isnan())
    return bool(same.all())


class _InliningTracer(fx.Tracer):
    """A tracer that traces through every module, torch's own layers included."""

    def is_leaf_module(self, m: nn.Module, module_qualified_name: str) -> bool:
        return False


def _lift_attributes(graph: fx.Graph, root: nn.Module) -> list[Any]:
    """Turn every ``get_attr`` node into a leading placeholder; returns the objects (the
    model's parameters, buffers and traced constants) to pass for them, in order."""
    values: list[Any] = []
    first = next(iter(graph.nodes))
    for node in [n for n in graph.nodes if n.op == "get_attr"]:
        with graph.inserting_before(first):
            placeholder = graph.placeholder(f"bound_{len(values)}")
        node.replace_all_uses_with(placeholder)
        graph.erase_node(node)
        values.append(_resolve(root, node.target))
    return values


def _resolve(root: nn.Module, dotted: str) -> Any:
    value: Any = root
    for name in dotted.split("."):
        value = getattr(value, name)
    return value
