"""The registry of training methods (robomimic's ``register_algo_factory_func`` idea).

A :class:`MethodSpec` names, as ``"module:attribute"`` strings, the config class, the model class
and the processor class of one method, so importing the registry (and listing methods) costs no
torch import; the heavy modules are imported the first time a model is built.
"""

from __future__ import annotations

import dataclasses
import importlib
from typing import Any, Literal

DataRate = Literal["decision", "control"]


class UnknownMethodError(KeyError):
    """A method name that is not registered."""

    def __str__(self) -> str:  # KeyError quotes its argument; keep the message readable
        return str(self.args[0])


@dataclasses.dataclass(frozen=True)
class MethodSpec:
    """One trainable method.

    Attributes:
        name: registry key, also written into every checkpoint.
        data_rate: ``"decision"`` trains on ``*_train`` (one sample per 2 m decision, stacked and
            augmented); ``"control"`` trains on ``*_raw`` control frames (10 Hz).
        pretrained: True when the method is trained by stage ``pretrain`` and stage ``finetune``
            starts from that checkpoint; False for ablations trained from scratch in ``finetune``.
        init_from: method whose pretrain checkpoint initialises this method's finetune run.
        config: ``"module:Class"`` of the :class:`~bcnav_pipeline.policies.config_base.PolicyConfig`.
        model: ``"module:Class"`` of the ``torch.nn.Module``.
        processor: ``"module:Class"`` of the pre/post-processor (dataset stats, normalisation).
        description: one line for listings and reports.
    """

    name: str
    data_rate: DataRate
    pretrained: bool
    init_from: str | None
    config: str
    model: str
    processor: str
    description: str = ""

    def config_cls(self) -> Any:
        return _resolve(self.config)

    def model_cls(self) -> Any:
        return _resolve(self.model)

    def processor_cls(self) -> Any:
        return _resolve(self.processor)


_REGISTRY: dict[str, MethodSpec] = {}


def _resolve(path: str) -> Any:
    module_name, _, attribute = path.partition(":")
    return getattr(importlib.import_module(module_name), attribute)


def register_method(spec: MethodSpec) -> MethodSpec:
    """Add ``spec`` to the registry; registering a name twice is an error."""
    if spec.name in _REGISTRY and _REGISTRY[spec.name] != spec:
        raise ValueError(f"method {spec.name!r} is already registered")
    _REGISTRY[spec.name] = spec
    return spec


def get_method(name: str) -> MethodSpec:
    """The spec registered as ``name``; the error lists the known methods."""
    try:
        return _REGISTRY[name]
    except KeyError:
        raise UnknownMethodError(
            f"unknown method {name!r}; registered methods: {sorted(_REGISTRY)}"
        ) from None


def method_names() -> list[str]:
    return list(_REGISTRY)


_BC = "bcnav_pipeline.policies.bc"
_BOJ = "bcnav_pipeline.policies.bojarski"
_PFE = "bcnav_pipeline.policies.pfeiffer"

register_method(
    MethodSpec(
        name="bc",
        data_rate="decision",
        pretrained=True,
        init_from="bc",
        config=f"{_BC}.configuration_bc:BCConfig",
        model=f"{_BC}.modeling_bc:BCModel",
        processor=f"{_BC}.processor_bc:BCProcessor",
        description="Proposed waypoint classifier (paper §3.3): planner pretraining + human update.",
    )
)
register_method(
    MethodSpec(
        name="bc_separate",
        data_rate="decision",
        pretrained=True,
        init_from="bc_separate",
        config=f"{_BC}.configuration_bc:BCSeparateConfig",
        model=f"{_BC}.modeling_bc:BCModel",
        processor=f"{_BC}.processor_bc:BCProcessor",
        description="Ablation: bc with one conv branch per feature instead of one over both.",
    )
)
register_method(
    MethodSpec(
        name="bc_human_only",
        data_rate="decision",
        pretrained=False,
        init_from=None,
        config=f"{_BC}.configuration_bc:BCConfig",
        model=f"{_BC}.modeling_bc:BCModel",
        processor=f"{_BC}.processor_bc:BCProcessor",
        description="Ablation: the bc model trained on human demonstrations only.",
    )
)
register_method(
    MethodSpec(
        name="bojarski",
        data_rate="control",
        pretrained=True,
        init_from="bojarski",
        config=f"{_BOJ}.configuration_bojarski:BojarskiConfig",
        model=f"{_BOJ}.modeling_bojarski:BojarskiModel",
        processor=f"{_BOJ}.processor_bojarski:BojarskiProcessor",
        description="Baseline: PilotNet-style end-to-end (v, omega) from perception only.",
    )
)
register_method(
    MethodSpec(
        name="pfeiffer",
        data_rate="control",
        pretrained=True,
        init_from="pfeiffer",
        config=f"{_PFE}.configuration_pfeiffer:PfeifferConfig",
        model=f"{_PFE}.modeling_pfeiffer:PfeifferModel",
        processor=f"{_PFE}.processor_pfeiffer:PfeifferProcessor",
        description="Baseline: lidar sector minima + goal -> (v, omega), L1 loss.",
    )
)
