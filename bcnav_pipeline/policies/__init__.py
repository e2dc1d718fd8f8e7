"""Policies: a registry of methods, each a documented config + an ``nn.Module`` + a processor.

Public API::

    from bcnav_pipeline.policies import (
        MethodSpec, get_method, method_names, register_method,      # registry (no torch import)
        make_policy, default_config, compute_stats, Policy,         # lazy: imports torch
    )

Methods: ``bc`` (paper §3.3), ``bc_human_only`` (ablation), ``bojarski`` (PilotNet, 2016),
``pfeiffer`` (Pfeiffer et al. 2018). Each lives in ``policies/<method>/`` as
``configuration_*.py`` (a dataclass, no torch), ``modeling_*.py`` and ``processor_*.py``.
"""

from __future__ import annotations

from typing import Any

from bcnav_pipeline.policies.config_base import PolicyConfig, PolicyConfigError
from bcnav_pipeline.policies.registry import (
    MethodSpec,
    UnknownMethodError,
    get_method,
    method_names,
    register_method,
)

_LAZY = {
    "Policy": "bcnav_pipeline.policies.policy",
    "make_policy": "bcnav_pipeline.policies.policy",
    "default_config": "bcnav_pipeline.policies.policy",
    "compute_stats": "bcnav_pipeline.policies.policy",
}

__all__ = [
    "MethodSpec",
    "Policy",
    "PolicyConfig",
    "PolicyConfigError",
    "UnknownMethodError",
    "compute_stats",
    "default_config",
    "get_method",
    "make_policy",
    "method_names",
    "register_method",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        try:
            module = importlib.import_module(_LAZY[name])
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError(
                f"bcnav_pipeline.policies.{name} needs torch ({exc}); install the package's "
                "dependencies (pip install -e .)"
            ) from exc
        return getattr(module, name)
    raise AttributeError(f"module 'bcnav_pipeline.policies' has no attribute {name!r}")
