"""nav/dwa_kernel: the numba fast path of DWAPlanner.command gives the numpy reference's
commands exactly (same velocities bit for bit, same status), in free space, near walls, with
pass-through targets and with the goal map."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bcnav_pipeline.config import Params
from bcnav_pipeline.nav import dwa_kernel
from bcnav_pipeline.nav.local_planner import DWAPlanner
from bcnav_pipeline.nav.stack import NavStack
from bcnav_pipeline.worlds.model import Obstacle, SpawnRegion, World

pytestmark = pytest.mark.skipif(not dwa_kernel.AVAILABLE, reason="numba not installed")

WORLD = World(
    name="t", size_xy_m=(10.0, 6.0), target_labels=(), tasks={},
    obstacles=(
        Obstacle(name="split", label="wall", center_xy_m=(5.0, 2.0), size_xy_m=(0.2, 4.0)),
        Obstacle(name="box", label="wall", center_xy_m=(2.5, 4.0), size_xy_m=(0.8, 0.8)),
    ),
    spawn_regions=(SpawnRegion(min_xy_m=(1, 1), max_xy_m=(9, 5)),),
)


def _pair(stack: NavStack) -> tuple[DWAPlanner, DWAPlanner]:
    fast = stack.local_planner
    slow = DWAPlanner(fast.costmap, fast.params, fast.robot, fast.control_dt_s,
                      goal_costmap=fast.goal_costmap, cost_weight=fast.cost_weight,
                      use_kernel=False)
    assert fast.use_kernel and not slow.use_kernel
    return fast, slow


@pytest.mark.parametrize("goal_map", [True, False])
def test_kernel_matches_numpy_reference(goal_map: bool) -> None:
    p = Params()
    stack = NavStack.build(WORLD, p.nav, p.sim)
    fast, slow = _pair(stack)
    if not goal_map:
        fast.goal_costmap = slow.goal_costmap = None
    rng = np.random.default_rng(3)
    statuses = set()
    for case in range(300):
        pose = np.array([rng.uniform(0.4, 9.6), rng.uniform(0.4, 5.6), rng.uniform(-4, 4)])
        ang = pose[2] + rng.uniform(-2.0, 2.0)
        dist = rng.uniform(0.1, 3.0)
        wp = pose[:2] + dist * np.array([math.cos(ang), math.sin(ang)])
        vel = (float(rng.uniform(0, 1)), float(rng.uniform(-1.5, 1.5)))
        through = 0.0 if case % 3 else 1.0
        fast.reset()
        slow.reset()
        # several ticks per waypoint: the first builds the goal map (numpy), the rest use it
        for _ in range(3):
            a = fast.command(pose, vel, wp, through)
            b = slow.command(pose, vel, wp, through)
            assert (a.v_mps, a.omega_radps, a.status) == (b.v_mps, b.omega_radps, b.status), (
                case, pose, vel, wp)
            statuses.add(a.status)
            vel = (a.v_mps, a.omega_radps)
    assert statuses == {"driving", "reached", "blocked"}
