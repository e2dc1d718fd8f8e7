"""The data stages: planner demonstrations, human demonstrations (and the scripted stand-in), segmenting, augmenting."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from bcnav_pipeline.config.base import Section


class GenerateParams(Section):
    """Stage generate_planner_demos (paper §3.4.1, §4.2)."""

    episodes_per_suite: int = Field(200, ge=1, description="Random start/goal pairs per suite.")
    min_start_goal_distance_m: float = Field(4.0, ge=0, description="Minimum start-goal [m].")
    workers: int = Field(2, ge=1, description="Processes in the pool (executor process).")
    seed: int = Field(0, ge=0, description="Base seed; episode k uses seed + k.")


class ScriptedHumanParams(Section):
    """The scripted human stand-in (demos/scripted: its docstring states the operator model)."""

    clearance_m: float = Field(
        1.5, ge=0, description="Least berth kept from a noticed target-labelled obstacle [m]."
    )
    berth_spread_m: float = Field(
        0.5, ge=0, description="Each demo keeps clearance_m plus a uniform draw from [0, this] [m]."
    )
    bend_slope: float = Field(
        0.5, gt=0, description="Sideways shift of the bend per metre of route, easing in and out "
        "around a target [m/m]."
    )
    ordinary_clearance_m: float = Field(
        0.7, ge=0, description="The bend never takes the route nearer an unlabelled obstacle "
        "than this (or than the unbent route was, if nearer) [m]."
    )
    speed_mps: float = Field(0.6, gt=0, description="Mean cruise speed over demos [m/s].")
    speed_spread_mps: float = Field(
        0.1, ge=0, description="Std of the per-demo cruise speed around speed_mps [m/s]."
    )
    speed_jitter_mps: float = Field(
        0.08, ge=0, description="Within-demo speed noise std, AR(1) [m/s]."
    )
    heading_jitter_rad: float = Field(
        0.05, ge=0, description="Within-demo heading noise std, AR(1) [rad]."
    )
    lateral_bias_m: float = Field(
        0.3, ge=0, description="Std of each demo's own sideways offset from the route [m]."
    )
    lateral_wander_m: float = Field(
        0.6, ge=0, description="Std of the operator's sideways wander of the aim point [m]."
    )
    wander_correlation_s: float = Field(
        8.0, gt=0, description="Correlation time of the sideways wander [s]."
    )
    reaction_lag_s: float = Field(
        0.3, ge=0, description="Least lag from percept to applied command [s]."
    )
    reaction_lag_spread_s: float = Field(
        0.3, ge=0, description="Each demo's lag is reaction_lag_s plus a uniform draw from "
        "[0, this] [s]."
    )
    lookahead_m: float = Field(
        1.2, gt=0, description="Pure-pursuit aim distance along the route [m]."
    )
    goal_tolerance_m: float = Field(
        0.3, gt=0, description="A demonstration ends this close to the goal [m]."
    )
    max_duration_s: float = Field(
        300.0, gt=0, description="An attempt that takes longer fails [s]."
    )
    max_attempts: int = Field(
        5, ge=1, description="Attempts (seeds seed, seed+1, ...) before a demo fails."
    )


class IngestParams(Section):
    """Stage ingest_human_demos (paper §4.2)."""

    source: Literal["scripted", "recordings"] = Field(
        "scripted", description="'scripted' stand-in, or 'recordings' in raw_dir."
    )
    raw_dir: str = Field("datasets/raw", description="Folder of real recordings, per suite.")
    demos_per_task: int = Field(
        4, ge=1, description="Scripted demonstrations per human task of a train world (paper: 4)."
    )
    eval_demos_per_task: int = Field(
        4, ge=0, description="Scripted held-out reference demonstrations per eval task [-]."
    )
    seed: int = Field(0, ge=0, description="Seed of the scripted stand-in.")
    workers: int = Field(
        1, ge=1, description="Processes for scripting and re-simulating demos (executor "
        "process; a demo is short, so 1 beats a spawn pool on small runs) [-]."
    )
    max_speed_mps: float = Field(2.0, gt=0, description="Faster recordings are rejected [m/s].")
    max_jump_m: float = Field(0.5, gt=0, description="Larger pose jumps are teleports [m].")
    scripted: ScriptedHumanParams = Field(
        default_factory=ScriptedHumanParams, description="The scripted human stand-in."
    )


class SegmentParams(Section):
    """Stage segment (paper §3.4.2)."""

    displacement_m: float = Field(2.0, gt=0, description="Segment displacement [m].")
    all_phases: bool = Field(
        True,
        description="Human demonstrations: cut every drive from each start frame up to its first "
        "segment's end, one decision episode per phase, and train on one drawn phase per "
        "demonstration each epoch (not in the paper); false: from the first frame only (the paper).",
    )


class AugmentParams(Section):
    """Stage augment (paper §4.2.1)."""

    rotation_deg: float = Field(45.0, gt=0, lt=180, description="Corrective rotation [deg].")
    enabled: bool = Field(True, description="Add corrective frames, rotated and lateral (off for "
                          "an ablation: main frames only).")
    lateral_shift_m: float = Field(
        0.5, ge=0, le=2.0,
        description="Human demonstrations only: also add each decision as seen from this far to "
        "its left and to its right, rescanned there and labelled with the class that rejoins the "
        "demonstrated segment's end (lateral corrective frames; not in the paper) [m]; 0: none "
        "(the paper's augmentation).",
    )
