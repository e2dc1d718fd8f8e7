"""The one typed schema of ``params.yaml``.

Every field carries its unit in its name or its description. Unknown keys, wrong types and
out-of-range values are errors; :func:`load_params` names the offending key and the file it came
from. Sections are owned by the subsystem named in their docstring; stages read slices of it.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator


class ParamsError(ValueError):
    """Bad parameters: the message names the key and the file (or override) it came from."""


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", validate_assignment=True)


# ---------------------------------------------------------------------------------------------
# Suites and simulation
# ---------------------------------------------------------------------------------------------


class SuiteParams(_Section):
    """A pair of worlds: one to train in, one to test in."""

    train_world: str = Field(description="World name used for demonstrations and training.")
    test_world: str = Field(description="Unseen world used only for evaluation.")


class RobotParams(_Section):
    """Clearpath Husky geometry and limits (sim/, nav/)."""

    length_m: float = Field(0.990, gt=0, description="Chassis length [m].")
    width_m: float = Field(0.670, gt=0, description="Chassis width [m].")
    height_m: float = Field(0.390, gt=0, description="Chassis height [m].")
    max_speed_mps: float = Field(1.0, gt=0, description="Maximum forward speed [m/s].")
    max_reverse_speed_mps: float = Field(0.0, ge=0, description="Maximum reverse speed [m/s].")
    max_yaw_rate_radps: float = Field(1.5, gt=0, description="Maximum yaw rate [rad/s].")
    max_accel_mps2: float = Field(2.0, gt=0, description="Linear acceleration limit [m/s^2].")
    max_yaw_accel_radps2: float = Field(4.0, gt=0, description="Yaw acceleration limit [rad/s^2].")


class LidarParams(_Section):
    """360 deg planar lidar (sim/sensors)."""

    num_beams: int = Field(72, ge=8, description="Beams over 360 deg; beam i at i*360/n deg.")
    max_range_m: float = Field(10.0, gt=0, description="Maximum range [m]; misses read this.")
    noise_std_m: float = Field(0.0, ge=0, description="Gaussian range noise std [m].")
    mount_height_m: float = Field(0.3, gt=0, description="Beam plane height above floor [m].")


class SemanticParams(_Section):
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


class DynamicParams(_Section):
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


class SimParams(_Section):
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


class FeatureParams(_Section):
    """State features (features.py, paper §3.1)."""

    stack_size: int = Field(2, ge=1, description="Temporal stack depth m (paper: 2).")
    bearing_bins: int = Field(20, ge=2, description="Bins of the goal-bearing encoding f_B.")


class ActionParams(_Section):
    """The 9 waypoint classes (actions.py, paper §3.2)."""

    num_waypoints: int = Field(9, ge=2, description="Number of waypoint classes L.")
    span_deg: float = Field(180.0, gt=0, le=360, description="Arc spanned, centred ahead [deg].")
    radius_m: float = Field(2.0, gt=0, description="Waypoint distance from the robot [m].")


# ---------------------------------------------------------------------------------------------
# Navigation stack
# ---------------------------------------------------------------------------------------------


class CostmapParams(_Section):
    """Occupancy costmap with Nav2-style inflation (nav/costmap)."""

    resolution_m: float = Field(0.05, gt=0, le=1.0, description="Cell size [m].")
    inflation_radius_m: float = Field(0.55, ge=0, description="Inflation radius [m] (Nav2).")
    cost_scaling_factor: float = Field(10.0, gt=0, description="Exponential decay [1/m] (Nav2).")
    semantic_extra_inflation_m: float = Field(
        1.0, ge=0, description="Extra inflation around target-labelled obstacles [m]."
    )


class LocalPlannerParams(_Section):
    """DWA-style differential-drive local planner (nav/local_planner)."""

    sim_time_s: float = Field(1.5, gt=0, description="Trajectory rollout horizon [s].")
    linear_samples: int = Field(7, ge=2, description="Velocity samples for v.")
    angular_samples: int = Field(15, ge=2, description="Velocity samples for omega.")
    goal_tolerance_m: float = Field(0.25, gt=0, description="Waypoint reached within [m].")
    timeout_s: float = Field(15.0, gt=0, description="Give up on a waypoint after [s].")
    path_distance_bias: float = Field(1.0, ge=0, description="Weight of distance to waypoint.")
    obstacle_cost_bias: float = Field(
        0.005, ge=0, description="Weight of the costmap cost gained along an arc [1/cost unit]; "
        "0.005 makes a lethal-adjacent arc (252) weigh like 1.26 m of goal distance."
    )
    heading_bias: float = Field(0.3, ge=0, description="Weight of heading error.")
    footprint_padding_m: float = Field(
        0.03, ge=0, description="Clearance kept beyond the footprint's covering circles [m]."
    )
    progress_timeout_s: float = Field(
        3.0, gt=0, description="Blocked when the waypoint got no 5 cm closer for this long [s]."
    )


class GlobalPlannerParams(_Section):
    """Cost-aware grid planner (nav/global_planner): Dijkstra potential from the goal."""

    resolution_m: float = Field(
        0.1, gt=0, le=1.0, description="Planning-grid cell size [m], coarser than the costmap "
        "for speed (62x31 m world at 0.1 m: ~15-25 ms per new goal, ~0.1 ms per re-plan)."
    )
    cost_weight: float = Field(
        3.0, ge=0, description="Edge cost = length * (1 + cost_weight * cost/252) [-]."
    )


class NavParams(_Section):
    """The move_base-like stack (nav/)."""

    costmap: CostmapParams = Field(default_factory=CostmapParams, description="Costmap and inflation.")
    local: LocalPlannerParams = Field(default_factory=LocalPlannerParams, description="DWA local planner.")
    global_planner: GlobalPlannerParams = Field(
        default_factory=GlobalPlannerParams, description="Cost-aware global planner on the costmap."
    )
    lookahead_m: float = Field(2.0, gt=0, description="Sub-goal distance along the plan [m].")
    waypoint_pass_through_m: float = Field(
        1.5, ge=0, description="The planner demonstrator's local planner aims this far beyond "
        "each waypoint and counts it reached when passed within 0.5 m, so the robot keeps its "
        "speed between decisions [m]; 0 stops at every waypoint (plain DWA goal approach)."
    )
    goal_tolerance_m: float = Field(0.8, gt=0, description="Goal reached within [m].")
    max_decisions: int = Field(100, ge=1, description="Decision budget per episode.")


# ---------------------------------------------------------------------------------------------
# Stages
# ---------------------------------------------------------------------------------------------


class GenerateParams(_Section):
    """Stage generate_planner_demos (paper §3.4.1, §4.2)."""

    episodes_per_suite: int = Field(200, ge=1, description="Random start/goal pairs per suite.")
    min_start_goal_distance_m: float = Field(4.0, ge=0, description="Minimum start-goal [m].")
    workers: int = Field(2, ge=1, description="Processes in the pool (executor process).")
    seed: int = Field(0, ge=0, description="Base seed; episode k uses seed + k.")


class ScriptedHumanParams(_Section):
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
        0.2, ge=0, description="Std of each demo's own sideways offset from the route [m]."
    )
    lateral_wander_m: float = Field(
        0.3, ge=0, description="Std of the operator's sideways wander of the aim point [m]."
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


class IngestParams(_Section):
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


class SegmentParams(_Section):
    """Stage segment (paper §3.4.2)."""

    displacement_m: float = Field(2.0, gt=0, description="Segment displacement [m].")


class AugmentParams(_Section):
    """Stage augment (paper §4.2.1)."""

    rotation_deg: float = Field(45.0, gt=0, lt=180, description="Corrective rotation [deg].")
    enabled: bool = Field(True, description="Add corrective frames (off for an ablation).")


class TrainPhaseParams(_Section):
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


class TrainParams(_Section):
    """Stages pretrain and finetune (paper §3.4, §4.2)."""

    methods: list[Literal["bc", "bojarski", "pfeiffer", "bc_human_only"]] = Field(
        default_factory=lambda: ["bc", "bojarski", "pfeiffer", "bc_human_only"],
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
        default_factory=lambda: TrainPhaseParams(epochs=50), description="Fine-tuning on human data (paper: 50 epochs)."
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


class EvaluateParams(_Section):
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
                "bc_masked"]
    ] = Field(
        default_factory=lambda: ["bc", "bojarski", "pfeiffer", "planner", "bc_pretrain_only",
                                 "bc_human_only", "bc_masked"],
        description="Methods evaluated: bc (proposed), the baselines, and the extra rows.",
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


class ParallelParams(_Section):
    """Where the work units of generate_planner_demos, ingest_human_demos, pretrain, finetune
    and evaluate run (bcnav_pipeline.parallel). Results do not depend on it."""

    executor: Literal["process", "ray"] = Field(
        "process", description="'process': this process, or a spawn pool of the stage's workers; "
        "'ray': one-CPU Ray tasks on the cluster at ray_address (the stages' workers are unused)."
    )
    ray_address: str | None = Field(
        None, description="Ray cluster address (e.g. 'auto'); None starts a local instance."
    )


class ReportParams(_Section):
    """Stage report (paper Fig. 3-4)."""

    alpha: float = Field(0.05, gt=0, lt=1, description="Family-wise significance level.")
    bootstrap_samples: int = Field(2000, ge=100, description="Bootstrap resamples over seeds.")
    rollouts_per_method_in_map: int = Field(
        1, ge=0, description="Sample rollouts drawn in the Fig. 3 map per method and task."
    )


class StudyParams(_Section):
    """The data-efficiency study (``bcnav study demos``): bc fine-tuned on fewer or more human
    demonstrations, everything else as in the main run. No stage reads these."""

    demo_counts: list[int] = Field(
        default_factory=lambda: [1, 2, 4],
        description="Human demonstrations per human task of a train world to fine-tune bc with "
        "(scripted source); the study always adds ingest.demos_per_task, the main run's count [-].",
    )

    @field_validator("demo_counts")
    @classmethod
    def _distinct_counts(cls, counts: list[int]) -> list[int]:
        if not counts:
            raise ValueError("at least one demonstration count is required")
        if len(set(counts)) != len(counts) or min(counts) < 1:
            raise ValueError(f"demo counts must be distinct and at least 1, got {counts}")
        return counts


class Params(_Section):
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


# ---------------------------------------------------------------------------------------------
# Loading: layered files + -S overrides, with the origin of every key kept for error messages
# ---------------------------------------------------------------------------------------------


def get_dotted(data: dict[str, Any], key: str) -> Any:
    node: Any = data
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise KeyError(key)
        node = node[part]
    return node


def _set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    node = data
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = {}
            node[part] = child
        node = child
    node[parts[-1]] = value


def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(data, dict) or not data:
        return {prefix: data} if prefix else {}
    out: dict[str, Any] = {}
    for key, value in data.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict) and value:
            out.update(_flatten(value, path))
        out[path] = value
    return out


def _deep_merge(base: dict[str, Any], layer: dict[str, Any]) -> dict[str, Any]:
    merged = copy.deepcopy(base)
    for key, value in layer.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _deep_merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _read_yaml_mapping(path: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError as exc:
        raise ParamsError(f"{path}: params file not found") from exc
    except yaml.YAMLError as exc:
        raise ParamsError(f"{path}: not valid YAML: {exc}") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParamsError(f"{path}: expected a mapping of parameters at the top level")
    return data


def parse_override(text: str) -> tuple[str, Any]:
    """``key.path=value`` with the value parsed as YAML (``3``, ``0.5``, ``[0, 1]``, ``ray``)."""
    if "=" not in text:
        raise ParamsError(f"-S {text!r}: expected key.path=value")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ParamsError(f"-S {text!r}: empty key")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError as exc:
        raise ParamsError(f"-S {text!r}: value is not valid YAML: {exc}") from exc
    return key, value


def load_params(
    files: list[Path] | tuple[Path, ...],
    overrides: list[str] | tuple[str, ...] = (),
) -> Params:
    """Load ``files`` in order (later layers win), apply ``-S`` overrides and validate.

    Raises :class:`ParamsError` naming the key and its origin (a file or ``-S``).
    """
    merged: dict[str, Any] = {}
    origin: dict[str, str] = {}
    for path in files:
        layer = _read_yaml_mapping(Path(path))
        for key in _flatten(layer):
            origin[key] = str(path)
        merged = _deep_merge(merged, layer)
    for text in overrides:
        key, value = parse_override(text)
        _set_dotted(merged, key, value)
        origin[key] = f"-S {text}"
        for sub in _flatten(value, key):
            origin[sub] = f"-S {text}"
    try:
        params = Params.model_validate(merged)
    except ValidationError as exc:
        messages = []
        for error in exc.errors():
            key = ".".join(str(p) for p in error["loc"])
            source = _origin_of(key, origin, files)
            if error["type"] == "extra_forbidden":
                messages.append(f"{source}: unknown key {key!r}")
            else:
                messages.append(f"{source}: key {key!r}: {error['msg']}")
        raise ParamsError("; ".join(messages)) from None
    _check_suite_worlds(params, origin, files)
    return params


def _check_suite_worlds(
    params: Params, origin: dict[str, str], files: list[Path] | tuple[Path, ...]
) -> None:
    """Every suite's worlds exist (built-in or on BCNAV_WORLDS_PATH) and load, validated for
    the configured robot, so a bad world stops the run before any stage starts."""
    from bcnav_pipeline.worlds.loader import load_world  # numpy: not for every `import config`
    from bcnav_pipeline.worlds.model import WorldFileError

    messages = []
    for suite_name, suite in params.suites.items():
        for field in ("train_world", "test_world"):
            key = f"suites.{suite_name}.{field}"
            try:
                load_world(getattr(suite, field), robot=params.sim.robot)
            except WorldFileError as exc:
                messages.append(f"{_origin_of(key, origin, files)}: key {key!r}: {exc}")
    if messages:
        raise ParamsError("; ".join(dict.fromkeys(messages)))


def _origin_of(key: str, origin: dict[str, str], files: list[Path] | tuple[Path, ...]) -> str:
    probe = key
    while probe:
        if probe in origin:
            return origin[probe]
        probe = probe.rpartition(".")[0]
    return str(files[0]) if files else "<defaults>"


def default_params_yaml() -> str:
    """The defaults of the schema as YAML (what ``params.yaml`` starts as)."""
    return yaml.safe_dump(Params().model_dump(mode="json"), sort_keys=False)
