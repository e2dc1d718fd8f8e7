"""The built-in stages, one thin module each, listed in pipeline order.

A module here defines ``STAGE`` (a :class:`bcnav_pipeline.pipeline.Stage`). Adding a stage means
adding a module and its name below; the runner itself does not change.
"""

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
