"""Evaluation, the report and where work units run."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator

from bcnav_pipeline.config.base import Section


class EvaluateParams(Section):
    """Stage evaluate (paper §4.1, §4.3)."""

    trials_per_task: int = Field(50, ge=1, description="Trials per task and method.")
    success_radius_m: float = Field(0.8, gt=0, description="Success within [m] of the goal.")
    max_decisions: int = Field(100, ge=1, description="Decision budget per trial.")
    start_jitter_m: float = Field(0.2, ge=0, description="Start position jitter std [m].")
    start_yaw_jitter_rad: float = Field(0.1, ge=0, description="Start yaw jitter std [rad].")
    lidar_noise_std_m: float = Field(0.02, ge=0, description="Lidar noise during trials [m].")
    seed: int = Field(0, ge=0, description="Base seed of trial k.")
    workers: int = Field(2, ge=1, description="Processes in the pool (executor process).")
    methods: list[
        Literal["bc", "bojarski", "pfeiffer", "planner", "bc_pretrain_only", "bc_human_only",
                "bc_masked", "bc_separate", "human_route"]
    ] = Field(
        default_factory=lambda: ["bc", "bojarski", "pfeiffer", "planner", "bc_pretrain_only",
                                 "bc_human_only", "bc_masked", "bc_separate", "human_route"],
        description="Methods evaluated: bc (proposed), the baselines, the extra rows, and the "
        "human route followed through the waypoint action layer (a reference).",
    )
    decision_time_s: float = Field(
        4.0, gt=0,
        description="Simulated time one decision is worth [s]: the end-to-end baselines get "
        "max_decisions * decision_time_s of simulated time, and their decision_steps are "
        "ceil(time_s / decision_time_s).",
    )
    path_resample_points: int = Field(
        200, ge=2, description="Arc-length resampling of rollouts and demos for the MHD."
    )


class ParallelParams(Section):
    """Where the work units of generate_planner_demos, ingest_human_demos, pretrain, finetune
    and evaluate run (bcnav_pipeline.parallel). Results do not depend on it."""

    executor: Literal["process", "ray"] = Field(
        "process", description="'process': this process, or a spawn pool of the stage's workers; "
        "'ray': one-CPU Ray tasks on the cluster at ray_address (the stages' workers are unused)."
    )
    ray_address: str | None = Field(
        None, description="Ray cluster address (e.g. 'auto'); None starts a local instance."
    )


class ReportParams(Section):
    """Stage report (paper Fig. 3-4)."""

    alpha: float = Field(0.05, gt=0, lt=1, description="Family-wise significance level.")
    bootstrap_samples: int = Field(2000, ge=100, description="Bootstrap resamples over seeds.")
    rollouts_per_method_in_map: int = Field(
        1, ge=0, description="Sample rollouts drawn in the Fig. 3 map per method and task."
    )


class StudyParams(Section):
    """The data-efficiency study (``bcnav study demos``): bc fine-tuned on fewer or more human
    demonstrations, everything else as in the main run. Of the stages only ``report`` reads
    them (its page names the counts the study runs)."""

    demo_counts: list[int] = Field(
        default_factory=lambda: [1, 2, 4, 8, 16],
        description="Human demonstrations per human task of a train world to fine-tune bc with "
        "(scripted source); the study always adds ingest.demos_per_task, the main run's count. "
        "The default goes past the paper's 4 per task (a dozen per world), to show whether more "
        "demonstrations still move the result [-].",
    )

    @field_validator("demo_counts")
    @classmethod
    def _distinct_counts(cls, counts: list[int]) -> list[int]:
        if not counts:
            raise ValueError("at least one demonstration count is required")
        if len(set(counts)) != len(counts) or min(counts) < 1:
            raise ValueError(f"demo counts must be distinct and at least 1, got {counts}")
        return counts
