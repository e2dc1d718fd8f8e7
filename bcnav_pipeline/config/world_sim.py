"""Suites, the simulated robot and its sensors, state features and waypoint classes."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from bcnav_pipeline.config.base import Section


class SuiteParams(Section):
    """A pair of worlds: one to train in, one to test in."""

    train_world: str = Field(description="World name used for demonstrations and training.")
    test_world: str = Field(description="Unseen world used only for evaluation.")


class RobotParams(Section):
    """Clearpath Husky geometry and limits (sim/, nav/)."""

    length_m: float = Field(0.990, gt=0, description="Chassis length [m].")
    width_m: float = Field(0.670, gt=0, description="Chassis width [m].")
    height_m: float = Field(0.390, gt=0, description="Chassis height [m].")
    max_speed_mps: float = Field(1.0, gt=0, description="Maximum forward speed [m/s].")
    max_reverse_speed_mps: float = Field(0.0, ge=0, description="Maximum reverse speed [m/s].")
    max_yaw_rate_radps: float = Field(1.5, gt=0, description="Maximum yaw rate [rad/s].")
    max_accel_mps2: float = Field(2.0, gt=0, description="Linear acceleration limit [m/s^2].")
    max_yaw_accel_radps2: float = Field(4.0, gt=0, description="Yaw acceleration limit [rad/s^2].")


class LidarParams(Section):
    """360 deg planar lidar (sim/sensors)."""

    num_beams: int = Field(72, ge=8, description="Beams over 360 deg; beam i at i*360/n deg.")
    max_range_m: float = Field(10.0, gt=0, description="Maximum range [m]; misses read this.")
    noise_std_m: float = Field(0.0, ge=0, description="Gaussian range noise std [m].")
    mount_height_m: float = Field(0.3, gt=0, description="Beam plane height above floor [m].")


class SemanticParams(Section):
    """Four 120 deg corner cameras giving a 72-segment target-visibility vector (sim/sensors)."""

    num_segments: int = Field(72, ge=8, description="Segments over 360 deg.")
    camera_hfov_deg: float = Field(120.0, gt=0, le=360, description="Per-camera HFOV [deg].")
    max_range_m: float = Field(10.0, gt=0, description="Maximum visibility range [m].")
    rays_per_segment: int = Field(
        2, ge=1, description="Rays cast per segment (spread over its 5 deg) for occlusion."
    )
    camera_mount_height_m: float = Field(
        0.35, gt=0, description="Height of the four corner cameras above the floor [m]."
    )


class DynamicParams(Section):
    """The 'dynamic' motion model: the Husky URDF's four wheels under velocity control."""

    physics_rate_hz: float = Field(240.0, gt=0, description="pybullet physics step rate [Hz].")
    wheel_radius_m: float = Field(0.17775, gt=0, description="Wheel radius [m] (URDF).")
    track_width_m: float = Field(
        1.5,
        gt=0,
        description=(
            "Effective track [m] mapping (v, omega) to wheel speeds. Skid steer slips: the "
            "URDF's wheels are 0.571 m apart, but 1.5 m makes pybullet's steady-state yaw rate "
            "match the command (in-place, arcs) within about 20%."
        ),
    )
    wheel_max_torque_nm: float = Field(60.0, gt=0, description="Motor torque limit per wheel [N m].")


class SimParams(Section):
    """pybullet simulation (sim/)."""

    control_rate_hz: float = Field(10.0, gt=0, description="Control and recording rate [Hz].")
    motion_model: Literal["kinematic", "dynamic"] = Field(
        "kinematic", description="'kinematic' unicycle integration or 'dynamic' URDF wheels."
    )
    robot: RobotParams = Field(default_factory=RobotParams, description="Husky geometry and limits.")
    lidar: LidarParams = Field(default_factory=LidarParams, description="72-beam 360 deg lidar.")
    semantic: SemanticParams = Field(
        default_factory=SemanticParams, description="Four corner cameras -> 72-segment vector."
    )
    dynamic: DynamicParams = Field(
        default_factory=DynamicParams, description="Husky URDF wheel control (motion_model dynamic)."
    )


class FeatureParams(Section):
    """State features (features.py, paper §3.1)."""

    stack_size: int = Field(2, ge=1, description="Temporal stack depth m (paper: 2).")
    bearing_bins: int = Field(20, ge=2, description="Bins of the goal-bearing encoding f_B.")


class ActionParams(Section):
    """The 9 waypoint classes (actions.py, paper §3.2)."""

    num_waypoints: int = Field(9, ge=2, description="Number of waypoint classes L.")
    span_deg: float = Field(180.0, gt=0, le=360, description="Arc spanned, centred ahead [deg].")
    radius_m: float = Field(2.0, gt=0, description="Waypoint distance from the robot [m].")
