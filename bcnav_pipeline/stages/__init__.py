"""The built-in stages, one thin module each, listed in pipeline order, and the registry.

A module here defines ``STAGE`` (a :class:`bcnav_pipeline.pipeline.Stage`). Adding a stage means
adding a module and its name below; the runner itself does not change.

:func:`default_registry` loads them: ``BCNAV_STAGE_PLUGINS`` names extra modules
(comma-separated), appended after the built-in stages; ``BCNAV_STAGE_MODULES`` replaces the
built-in list altogether (tests use it). Each module defines ``STAGE`` or ``STAGES``.
"""

from __future__ import annotations

import os

from bcnav_pipeline.pipeline import Registry

STAGE_MODULES: list[str] = [
    "generate_planner_demos",
    "ingest_human_demos",
    "segment",
    "augment",
    "pretrain",
    "finetune",
    "evaluate",
    "report",
]
PLUGINS_ENV = "BCNAV_STAGE_PLUGINS"
MODULES_ENV = "BCNAV_STAGE_MODULES"


def _module_names(env: str) -> list[str]:
    return [m.strip() for m in os.environ.get(env, "").split(",") if m.strip()]


def default_registry() -> Registry:
    """The built-in stages (or ``BCNAV_STAGE_MODULES``) plus ``BCNAV_STAGE_PLUGINS``."""
    if os.environ.get(MODULES_ENV) is not None:
        modules = _module_names(MODULES_ENV)
    else:
        modules = [f"{__name__}.{m}" for m in STAGE_MODULES]
    return Registry.from_modules(modules + _module_names(PLUGINS_ENV))
