"""The classical navigation stack: costmap, local and global planner."""

from __future__ import annotations

from pydantic import Field

from bcnav_pipeline.config.base import Section


class CostmapParams(Section):
    """Occupancy costmap with Nav2-style inflation (nav/costmap)."""

    resolution_m: float = Field(0.05, gt=0, le=1.0, description="Cell size [m].")
    inflation_radius_m: float = Field(0.55, ge=0, description="Inflation radius [m] (Nav2).")
    cost_scaling_factor: float = Field(10.0, gt=0, description="Exponential decay [1/m] (Nav2).")


class LocalPlannerParams(Section):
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


class GlobalPlannerParams(Section):
    """Cost-aware grid planner (nav/global_planner): Dijkstra potential from the goal."""

    resolution_m: float = Field(
        0.1, gt=0, le=1.0, description="Planning-grid cell size [m], coarser than the costmap "
        "for speed (`bcnav bench nav --only plan` times it)."
    )
    cost_weight: float = Field(
        3.0, ge=0, description="Edge cost = length * (1 + cost_weight * cost/252) [-]."
    )


class NavParams(Section):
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
