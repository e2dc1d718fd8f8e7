"""The training stages: pretrain and finetune."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator

from bcnav_pipeline.config.base import Section


class TrainPhaseParams(Section):
    """One training phase."""

    epochs: int = Field(description="Epochs over the training set.", ge=1)
    batch_size: int = Field(9, ge=1, description="Samples per batch (paper: 9).")
    learning_rate: float = Field(1e-3, gt=0, description="Adam learning rate.")
    validation_fraction: float = Field(
        0.0, ge=0, lt=1, description="Share of episodes held out for validation, in [0, 1)."
    )
    max_control_frames_per_epoch: int | None = Field(
        3000,
        ge=1,
        description=(
            "Control-rate baselines only: each epoch trains on a fresh random subset of at most "
            "this many control frames (null: all), about the decision samples bc sees per epoch, "
            "so every method gets the same step budget. Decision-rate methods use every sample."
        ),
    )
    mirror: bool = Field(
        False,
        description="Every method trains on its rows and their left-right mirror images "
        "(lidar, semantic and bearing bins reflected about the heading, goal bearing negated, "
        "waypoint class k -> L-1-k, omega negated): side-balanced data for a rule without a "
        "side of its own, such as the wide berth. Wrong for a rule that prefers a side. Not in "
        "the paper; see bcnav_pipeline/training/mirror.py.",
    )


class TrainParams(Section):
    """Stages pretrain and finetune (paper §3.4, §4.2)."""

    methods: list[Literal["bc", "bojarski", "pfeiffer", "bc_human_only", "bc_separate"]] = Field(
        default_factory=lambda: ["bc", "bojarski", "pfeiffer", "bc_human_only", "bc_separate"],
        description="Methods to train.",
    )
    seeds: list[int] = Field(
        default_factory=lambda: [0, 1, 2],
        description="Training seeds: every trained method is trained and evaluated once per "
        "seed, and claims rest on the spread between them (three by default).",
    )
    pretrain: TrainPhaseParams = Field(
        default_factory=lambda: TrainPhaseParams(epochs=90), description="Pretraining on planner data (paper: 90 epochs)."
    )
    finetune: TrainPhaseParams = Field(
        default_factory=lambda: TrainPhaseParams(epochs=50, mirror=True),
        description="Fine-tuning on human data (paper: 50 epochs; with mirror images, not in the paper)."
    )
    num_threads: int = Field(1, ge=1, description="torch intra-op threads per process.")
    workers: int = Field(
        2, ge=1, description="Processes training independent (suite, method, seed) runs at once "
        "(executor process)."
    )
    checkpoint_every_epochs: int = Field(
        10, ge=1, description="Save a resumable checkpoint every this many epochs (and the last)."
    )

    @field_validator("seeds")
    @classmethod
    def _distinct_seeds(cls, seeds: list[int]) -> list[int]:
        if not seeds:
            raise ValueError("at least one training seed is required")
        if len(set(seeds)) != len(seeds) or min(seeds) < 0:
            raise ValueError(f"seeds must be distinct and non-negative, got {seeds}")
        return seeds
