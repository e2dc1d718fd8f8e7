"""nav/costmap and nav/footprint: lethal cells, Nav2 inflation values, semantic berth."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bcnav_pipeline.config import CostmapParams, RobotParams
from bcnav_pipeline.nav import (
    INSCRIBED,
    LETHAL,
    MAX_NON_OBSTACLE,
    Footprint,
    build_costmap,
    rasterize_obstacles,
)
from bcnav_pipeline.worlds.model import Obstacle, SpawnRegion, World


def make_world(obstacles, size=(10.0, 6.0), targets=()) -> World:
    return World(
        name="t", size_xy_m=size, obstacles=tuple(obstacles), target_labels=tuple(targets),
        tasks={}, spawn_regions=(SpawnRegion(min_xy_m=(1, 1), max_xy_m=(2, 2)),),
    )


def box(name, cx, cy, sx, sy, label="crate", yaw=0.0) -> Obstacle:
    return Obstacle(name=name, label=label, center_xy_m=(cx, cy), size_xy_m=(sx, sy), yaw_rad=yaw)


def test_footprint_radii_and_covering_circles_cover_the_rectangle():
    fp = Footprint.from_robot(RobotParams())
    assert fp.inscribed_radius_m == pytest.approx(0.335)
    assert fp.circumscribed_radius_m == pytest.approx(math.hypot(0.99, 0.67) / 2)
    offsets = fp.circle_offsets_m()
    np.testing.assert_allclose(offsets, [-0.33, 0.0, 0.33])
    # every point of the rectangle lies in a covering circle
    xs, ys = np.meshgrid(np.linspace(-0.495, 0.495, 41), np.linspace(-0.335, 0.335, 21))
    d = np.hypot(xs[..., None] - offsets, ys[..., None]).min(axis=-1)
    assert d.max() <= fp.circle_radius_m + 1e-9


def test_lethal_inscribed_and_exponential_decay_follow_nav2():
    params = CostmapParams(resolution_m=0.05, inflation_radius_m=0.55, cost_scaling_factor=10.0)
    world = make_world([box("b", 5.0, 3.0, 1.0, 1.0)])
    cm = build_costmap(world, params, RobotParams())
    assert cm.shape == (120, 200)
    assert cm.cost_at(np.array([5.0, 3.0])) == LETHAL
    assert cm.cost_at(np.array([5.45, 3.0])) == LETHAL  # inside the box
    # the world's outer edge is lethal, points off the map too
    assert cm.cost_at(np.array([0.01, 3.0])) == LETHAL
    assert cm.cost_at(np.array([-1.0, 3.0])) == LETHAL
    # 0.2 m from the box face: inside the inscribed radius (0.335)
    assert cm.cost_at(np.array([5.72, 3.0])) == INSCRIBED
    # cell centre at x = 5.925: 0.425 m from the nearest lethal cell centre (5.525 is the
    # last lethal cell, grown by half a cell diagonal) -> Nav2 exponential
    ix, iy = cm.cell_of(np.array([5.93, 3.01]))
    d = cm.distance_m[iy, ix]
    expected = math.floor(MAX_NON_OBSTACLE * math.exp(-10.0 * (d - 0.335)))
    assert 0.335 < d <= 0.55
    assert int(cm.cost[iy, ix]) == expected
    assert 0 < expected < MAX_NON_OBSTACLE
    # beyond the inflation radius: free
    assert cm.cost_at(np.array([6.5, 3.0])) == 0
    # conservative clearance: never more than the true distance to the box face
    assert cm.clearance_at(np.array([6.5, 3.0])) <= 1.0
    assert cm.clearance_at(np.array([6.5, 3.0])) >= 1.0 - 0.15


def test_rotated_box_and_cylinder_are_rasterised():
    world = make_world([
        box("r", 3.0, 3.0, 2.0, 0.2, yaw=math.pi / 4),
        Obstacle(name="c", label="post", shape="cylinder", center_xy_m=(7.0, 3.0), radius_m=0.3),
    ])
    grid = rasterize_obstacles(world, 0.05)
    def cell(x, y):
        return grid[int(y / 0.05), int(x / 0.05)]
    assert cell(3.0 + 0.6, 3.0 + 0.6)  # along the rotated box's axis
    assert not cell(3.0 + 0.6, 3.0 - 0.6)
    assert cell(7.0, 3.25) and not cell(7.0, 3.45)


def test_window_keeps_world_coordinates():
    world = make_world([box("b", 5.0, 3.0, 1.0, 1.0)])
    cm = build_costmap(world, CostmapParams(resolution_m=0.1), RobotParams())
    win = cm.window(np.array([4.0, 2.0]), np.array([6.0, 4.0]))
    assert win.origin_xy_m == pytest.approx((4.0, 2.0))
    for xy in ([5.03, 3.02], [4.22, 2.33], [5.93, 3.87]):
        assert win.cost_at(np.array(xy)) == cm.cost_at(np.array(xy))
    assert win.cost_at(np.array([1.0, 1.0])) == LETHAL  # off the window
    idx = win.flat_index(np.array([5.0, 100.0]), np.array([3.0, 3.0]))
    assert win.cost_table[idx].tolist() == [LETHAL, LETHAL]


def test_cell_of_one_point_equals_the_array_path():
    world = make_world([box("b", 5.0, 3.0, 1.0, 1.0)])
    cm = build_costmap(world, CostmapParams(resolution_m=0.05), RobotParams())
    win = cm.window(np.array([3.3, 1.7]), np.array([6.1, 4.4]))
    rng = np.random.default_rng(0)
    points = np.concatenate([rng.uniform(-2.0, 12.0, (300, 2)),
                             np.array([[0.0, 0.0], [3.35, 1.75], [-0.0, 5.999999], [1e30, -1e30],
                                       [np.nan, 1.0], [np.inf, 2.0]])])
    for costmap in (cm, win):
        for point in points:
            with np.errstate(invalid="ignore"):  # NaN and inf: the array path's cast
                one = costmap.cell_of(point)
                batch = costmap.cell_of(point[None])
            assert (int(one[0]), int(one[1])) == (int(batch[0][0]), int(batch[1][0])), point
