"""The whole schema: every section of ``params.yaml`` under one model."""

from __future__ import annotations

from typing import Any

from pydantic import BaseModel, Field, model_validator

from bcnav_pipeline.config.base import Section
from bcnav_pipeline.config.data_stages import (
    AugmentParams,
    GenerateParams,
    IngestParams,
    SegmentParams,
)
from bcnav_pipeline.config.dotted import get_dotted, set_dotted
from bcnav_pipeline.config.evaluation import (
    EvaluateParams,
    ParallelParams,
    ReportParams,
    StudyParams,
)
from bcnav_pipeline.config.nav import NavParams
from bcnav_pipeline.config.training import TrainParams
from bcnav_pipeline.config.world_sim import ActionParams, FeatureParams, SimParams, SuiteParams


class Params(Section):
    """All parameters of the pipeline (``params.yaml``)."""

    suites: dict[str, SuiteParams] = Field(
        default_factory=lambda: {
            "simple": SuiteParams(train_world="simple_train", test_world="simple_test"),
            "urban": SuiteParams(train_world="urban_train", test_world="urban_test"),
        },
        description="Suites by name; stages loop over them.",
    )
    sim: SimParams = Field(default_factory=SimParams, description="pybullet simulation and sensors.")
    features: FeatureParams = Field(default_factory=FeatureParams, description="State features (paper §3.1).")
    actions: ActionParams = Field(default_factory=ActionParams, description="Waypoint classes (paper §3.2).")
    nav: NavParams = Field(default_factory=NavParams, description="The classical navigation stack.")
    generate: GenerateParams = Field(default_factory=GenerateParams, description="Stage generate_planner_demos.")
    ingest: IngestParams = Field(default_factory=IngestParams, description="Stage ingest_human_demos.")
    segment: SegmentParams = Field(default_factory=SegmentParams, description="Stage segment.")
    augment: AugmentParams = Field(default_factory=AugmentParams, description="Stage augment.")
    train: TrainParams = Field(default_factory=TrainParams, description="Stages pretrain and finetune.")
    evaluate: EvaluateParams = Field(default_factory=EvaluateParams, description="Stage evaluate.")
    report: ReportParams = Field(default_factory=ReportParams, description="Stage report.")
    study: StudyParams = Field(
        default_factory=StudyParams, description="The data-efficiency study (bcnav study demos)."
    )
    parallel: ParallelParams = Field(
        default_factory=ParallelParams, description="Where stages' work units run."
    )

    @model_validator(mode="after")
    def _suites_nonempty(self) -> "Params":
        if not self.suites:
            raise ValueError("at least one suite is required")
        return self

    def slice(self, keys: list[str] | tuple[str, ...]) -> dict[str, Any]:
        """The values at dotted ``keys``, e.g. ``["suites", "sim.lidar"]``, as plain data."""
        data = self.model_dump(mode="json")
        return {key: get_dotted(data, key) for key in keys}

    def nested_slice(self, keys: list[str] | tuple[str, ...]) -> dict[str, Any]:
        """The values at dotted ``keys``, nested as in ``params.yaml``: valid params data on
        its own, defaults standing for the keys left out."""
        nested: dict[str, Any] = {}
        for key, value in self.slice(keys).items():
            set_dotted(nested, key, value)
        return nested


EXECUTION_KEYS = (
    "generate.workers",
    "ingest.workers",
    "train.workers",
    "train.checkpoint_every_epochs",
    "evaluate.workers",
    "parallel",
)
"""The keys that decide where and how work runs, never what it computes: no stage's
fingerprint holds them, and the report does not state them."""


def result_keys(model: type[BaseModel] = Params, prefix: str = "") -> tuple[str, ...]:
    """The coarsest dotted keys that cover every param except :data:`EXECUTION_KEYS`."""
    keys: list[str] = []
    for name, field in model.model_fields.items():
        key = f"{prefix}{name}"
        if key in EXECUTION_KEYS:
            continue
        if any(k.startswith(key + ".") for k in EXECUTION_KEYS):
            keys.extend(result_keys(field.annotation, prefix=key + "."))
        else:
            keys.append(key)
    return tuple(keys)


def result_params(params: Params) -> dict[str, Any]:
    """The params without :data:`EXECUTION_KEYS`, nested as in ``params.yaml``."""
    return params.nested_slice(result_keys())
