"""nav/dwa_kernel: the compiled scoring behind DWAPlanner.command gives the numpy reference's
commands exactly (tests/oracles/dwa_scoring.py: same velocities bit for bit, same status), in
free space, near walls, with pass-through targets and with the goal map."""

from __future__ import annotations

import math

import numpy as np
import pytest

from oracles.dwa_scoring import ReferenceDWAPlanner, arc_headings

from bcnav_pipeline.config import Params
from bcnav_pipeline.nav import dwa_kernel
from bcnav_pipeline.nav.costmap import Costmap
from bcnav_pipeline.nav.local_planner import DWAPlanner
from bcnav_pipeline.nav.stack import NavStack
from bcnav_pipeline.worlds.model import Obstacle, SpawnRegion, World

WORLD = World(
    name="t", size_xy_m=(10.0, 6.0), target_labels=(), tasks={},
    obstacles=(
        Obstacle(name="split", label="wall", center_xy_m=(5.0, 2.0), size_xy_m=(0.2, 4.0)),
        Obstacle(name="box", label="wall", center_xy_m=(2.5, 4.0), size_xy_m=(0.8, 0.8)),
    ),
    spawn_regions=(SpawnRegion(min_xy_m=(1, 1), max_xy_m=(9, 5)),),
)


@pytest.mark.parametrize("goal_map", [True, False])
def test_kernel_matches_numpy_reference(goal_map: bool) -> None:
    p = Params()
    stack = NavStack.build(WORLD, p.nav, p.sim)
    goal_costmap = stack.local_planner.goal_costmap if goal_map else None
    fast = DWAPlanner(stack.costmap, p.nav.local, p.sim.robot, 0.1, goal_costmap=goal_costmap)
    slow = ReferenceDWAPlanner(fast)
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
        # several ticks per waypoint: the first builds the goal map, the rest use it
        for _ in range(3):
            a = fast.command(pose, vel, wp, through)
            b = slow.command(pose, vel, wp, through)
            assert (a.v_mps, a.omega_radps, a.status) == (b.v_mps, b.omega_radps, b.status), (
                case, pose, vel, wp)
            statuses.add(a.status)
            vel = (a.v_mps, a.omega_radps)
    assert statuses == {"driving", "reached", "blocked"}


def _compare_on(costmap: Costmap, goal_costmap: Costmap | None, cases: int, seed: int,
                lo_xy: tuple[float, float], hi_xy: tuple[float, float]) -> set[str]:
    p = Params()
    fast = DWAPlanner(costmap, p.nav.local, p.sim.robot, 0.1, goal_costmap=goal_costmap)
    slow = ReferenceDWAPlanner(fast)
    rng = np.random.default_rng(seed)
    statuses = set()
    for case in range(cases):
        pose = np.array([rng.uniform(lo_xy[0], hi_xy[0]), rng.uniform(lo_xy[1], hi_xy[1]),
                         rng.uniform(-4, 4)])
        ang = pose[2] + rng.uniform(-2.0, 2.0)
        wp = pose[:2] + rng.uniform(0.1, 3.0) * np.array([math.cos(ang), math.sin(ang)])
        vel = (float(rng.uniform(0, 1)), float(rng.uniform(-1.5, 1.5)))
        fast.reset()
        slow.reset()
        for _ in range(3):
            a = fast.command(pose, vel, wp)
            b = slow.command(pose, vel, wp)
            assert (a.v_mps, a.omega_radps, a.status) == (b.v_mps, b.omega_radps, b.status), (
                case, pose, vel, wp)
            statuses.add(a.status)
            vel = (a.v_mps, a.omega_radps)
    return statuses


def _field_costmap(clearance: np.ndarray, res_m: float = 0.05) -> Costmap:
    ny, nx = clearance.shape
    cost = np.where(clearance < 0.4, 253, np.where(clearance < 0.6, 120, 0)).astype(np.uint8)
    return Costmap(cost=cost, clearance_m=clearance.astype(np.float32),
                   distance_m=(clearance + 0.07).astype(np.float32), resolution_m=res_m,
                   size_xy_m=(nx * res_m, ny * res_m))


def test_clearance_bounds_of_a_built_costmap():
    p = Params()
    cm = NavStack.build(WORLD, p.nav, p.sim).local_planner.costmap
    lip, zero_cost_m = dwa_kernel.clearance_bounds(cm.clearance_m, cm.cost, cm.resolution_m)
    # a distance transform changes by at most one cell per cell step: the octile factor alone
    assert lip == pytest.approx(math.sqrt(4.0 - 2.0 * math.sqrt(2.0)), rel=1e-4)
    assert zero_cost_m == pytest.approx(float(cm.clearance_m[cm.cost > 0].max()))
    assert (cm.cost[cm.clearance_m > zero_cost_m] == 0).all()
    inf_field = np.array([[1.0, np.inf], [1.0, 1.0]])
    assert dwa_kernel.clearance_bounds(inf_field, np.zeros((2, 2)), 0.05)[0] == math.inf
    assert dwa_kernel.clearance_bounds(np.ones((3, 3)), np.zeros((3, 3)), 0.05) == (0.0, -math.inf)


def test_kernel_matches_reference_where_lookups_are_skipped_or_not():
    """Skipping only drops lookups whose outcome is known: the commands stay identical on a
    smooth field with no lethal border (the map edge, i.e. the off-map sentinel, is the
    nearest obstacle), on a rough field (large lip: hardly anything skipped) and with the
    goal map."""
    ny, nx = 160, 240
    yy, xx = np.mgrid[0:ny, 0:nx] * 0.05
    smooth = np.minimum(np.hypot(xx - 6.0, yy - 4.0), 9.0)  # open except a post at (6, 4)
    smooth = np.maximum(smooth - 0.3, 0.0)
    cm = _field_costmap(smooth)
    lip, _ = dwa_kernel.clearance_bounds(cm.clearance_m, cm.cost, cm.resolution_m)
    assert lip < 1.2  # the fast path is active here
    statuses = _compare_on(cm, None, 250, seed=4, lo_xy=(0.0, 0.0), hi_xy=(12.0, 8.0))
    assert {"driving", "blocked"} <= statuses
    rough = smooth + np.random.default_rng(5).uniform(0.0, 0.5, smooth.shape)
    rough_cm = _field_costmap(rough)
    assert dwa_kernel.clearance_bounds(rough_cm.clearance_m, rough_cm.cost, 0.05)[0] > 5.0
    _compare_on(rough_cm, None, 150, seed=6, lo_xy=(0.0, 0.0), hi_xy=(12.0, 8.0))
    p = Params()
    stack = NavStack.build(WORLD, p.nav, p.sim)
    _compare_on(stack.local_planner.costmap, stack.local_planner.goal_costmap, 200, seed=7,
                lo_xy=(0.0, 0.0), hi_xy=(10.0, 6.0))


def test_reference_arc_headings_follow_the_angles_to_rounding():
    t = 0.1 * np.arange(16)
    omega = np.linspace(-1.9, 1.9, 15)
    for th0 in (-3.1, -0.4, 0.0, 1.2, 3.13):
        sin_th, cos_th = arc_headings(th0, omega, t)
        th = th0 + omega[:, None] * t[None, :]
        assert sin_th.shape == cos_th.shape == (15, 16)
        np.testing.assert_allclose(sin_th, np.sin(th), rtol=0, atol=1e-14)
        np.testing.assert_allclose(cos_th, np.cos(th), rtol=0, atol=1e-14)
        assert sin_th[:, 0].tolist() == [math.sin(th0)] * 15
