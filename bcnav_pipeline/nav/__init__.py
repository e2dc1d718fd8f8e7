"""The move_base-like navigation stack (pure numpy/scipy; no simulator import).

* :mod:`.costmap` — :func:`build_costmap` (Nav2 inflation, optional semantic berth),
  :class:`Costmap`, the cost constants;
* :mod:`.global_planner` — :class:`GlobalPlanner` (Dijkstra potential from the goal,
  cost-aware, 8-connected), :func:`lookahead_point`;
* :mod:`.local_planner` — :class:`DWAPlanner`, :func:`drive_to_waypoint`;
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
from bcnav_pipeline.nav.local_planner import (
    DWAPlanner,
    FollowResult,
    LocalCommand,
    drive_to_waypoint,
)

__all__ = [
    "FREE", "INSCRIBED", "LETHAL", "MAX_NON_OBSTACLE", "Costmap", "build_costmap", "inflate",
    "rasterize_obstacles", "Footprint", "GlobalPlanner", "NoPathError", "lookahead_point",
    "DWAPlanner", "FollowResult", "LocalCommand", "drive_to_waypoint",
]
