"""The move_base-like navigation stack (numpy/scipy, hot paths compiled with numba; no
pybullet).

* :mod:`.costmap` — :func:`build_costmap` (Nav2 inflation, optional semantic berth),
  :class:`Costmap`, the cost constants;
* :mod:`.global_planner` — :class:`GlobalPlanner` (Dijkstra potential from the goal,
  cost-aware, 8-connected), :func:`lookahead_point`;
* :mod:`.local_planner` — :class:`DWAPlanner` (its scoring compiled in :mod:`.dwa_kernel`);
* :mod:`.drive` — :func:`drive_to_waypoint`, one waypoint's control loop (compiled with the
  kinematic motion model);
* :mod:`.footprint` — :class:`Footprint` (inscribed/circumscribed radii, covering circles);
* :mod:`.stack` — :class:`NavStack`, everything built once for a world from params;
* :mod:`.sampling` — :func:`sample_start_goal` (random collision-free, connected pairs).
"""

from bcnav_pipeline.nav.costmap import (
    FREE,
    INSCRIBED,
    LETHAL,
    MAX_NON_OBSTACLE,
    Costmap,
    build_costmap,
    inflate,
    rasterize_obstacles,
)
from bcnav_pipeline.nav.footprint import Footprint
from bcnav_pipeline.nav.global_planner import GlobalPlanner, NoPathError, lookahead_point
from bcnav_pipeline.nav.drive import DriveResult, drive_to_waypoint
from bcnav_pipeline.nav.local_planner import DWAPlanner, LocalCommand
from bcnav_pipeline.nav.sampling import SamplingError, StartGoal, sample_start_goal
from bcnav_pipeline.nav.stack import NavStack

__all__ = [
    "FREE",
    "INSCRIBED",
    "LETHAL",
    "MAX_NON_OBSTACLE",
    "Costmap",
    "DWAPlanner",
    "DriveResult",
    "Footprint",
    "GlobalPlanner",
    "LocalCommand",
    "NavStack",
    "NoPathError",
    "SamplingError",
    "StartGoal",
    "build_costmap",
    "drive_to_waypoint",
    "inflate",
    "lookahead_point",
    "rasterize_obstacles",
    "sample_start_goal",
]
