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
    ) -> NavStack:
        """Build the stack: the local planner's costmap at full resolution (its collision checks
        need the true geometry), the global planner's on its coarser grid."""
        costmap = build_costmap(world, nav.costmap, sim.robot)
        planning = build_costmap(
            world, nav.costmap, sim.robot,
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
