"""Everything the navigation stack needs for one world, built once from params."""

from __future__ import annotations

import math
from dataclasses import dataclass

from bcnav_pipeline.config import NavParams, SimParams
from bcnav_pipeline.nav.costmap import Costmap, build_costmap
from bcnav_pipeline.nav.global_planner import GlobalPlanner
from bcnav_pipeline.nav.local_planner import DWAPlanner
from bcnav_pipeline.worlds.model import World


@dataclass
class NavStack:
    """The local costmap (``nav.costmap.resolution_m``), the planning costmap
    (``nav.global_planner.resolution_m``), the global planner and the DWA local planner."""

    world: World
    costmap: Costmap
    planning_costmap: Costmap
    global_planner: GlobalPlanner
    local_planner: DWAPlanner

    @classmethod
    def build(
        cls,
        world: World,
        nav: NavParams,
        sim: SimParams,
        semantic_extra_inflation_m: float = 0.0,
    ) -> NavStack:
        """Build the stack; ``semantic_extra_inflation_m`` > 0 gives the global planner the
        wide berth around target-labelled obstacles (the human stand-in). The local planner's
        costmap is always the plain one (its collision checks need the true geometry)."""
        costmap = build_costmap(world, nav.costmap, sim.robot)
        planning = build_costmap(
            world, nav.costmap, sim.robot,
            semantic_extra_inflation_m=semantic_extra_inflation_m,
            resolution_m=nav.global_planner.resolution_m,
        )
        local = DWAPlanner(
            costmap, nav.local, sim.robot, 1.0 / sim.control_rate_hz,
            goal_costmap=planning, cost_weight=nav.global_planner.cost_weight,
        )
        # The plan keeps out of gaps the local planner's footprint check refuses: sideways the
        # covering circles need ``required_clearance`` beyond the conservative lookup margin.
        min_clearance_m = (
            local.required_clearance_m
            + math.sqrt(2.0) * nav.costmap.resolution_m
            + nav.global_planner.resolution_m / 2.0
        )
        return cls(
            world=world,
            costmap=costmap,
            planning_costmap=planning,
            global_planner=GlobalPlanner(
                planning, cost_weight=nav.global_planner.cost_weight,
                min_clearance_m=min_clearance_m,
            ),
            local_planner=local,
        )
