"""2-D obstacle geometry: distances, gaps, the footprint checker and spawn sampling."""

import math

import numpy as np
import pytest

from bcnav_pipeline.worlds import Obstacle, load_world
from bcnav_pipeline.worlds.geometry import (
    FootprintCollisionChecker,
    box_corners_xy,
    distance_to_obstacle_m,
    distance_to_obstacles_m,
    footprint_corners_xy,
    gap_between_m,
    sample_spawn_points,
)

BOX = Obstacle(name="b", label="x", center_xy_m=(0.0, 0.0), size_xy_m=(2.0, 1.0))
TILTED = Obstacle(name="t", label="x", center_xy_m=(5.0, 0.0), size_xy_m=(2.0, 2.0), yaw_rad=math.pi / 4)
POST = Obstacle(name="p", label="x", shape="cylinder", center_xy_m=(0.0, 5.0), radius_m=0.5)


def test_distances_exact():
    pts = np.array([[0.0, 0.0], [3.0, 0.0], [2.0, 1.5], [0.0, -0.5]])
    np.testing.assert_allclose(distance_to_obstacle_m(pts, BOX), [0.0, 2.0, math.hypot(1, 1), 0.0])
    # The tilted square's corner points along -x: at x = 5 - sqrt(2).
    assert distance_to_obstacle_m(np.array([[3.0, 0.0]]), TILTED)[0] == pytest.approx(2 - math.sqrt(2))
    assert distance_to_obstacle_m(np.array([[0.0, 7.0]]), POST)[0] == pytest.approx(1.5)
    both = distance_to_obstacles_m(np.array([[0.0, 3.0]]), (BOX, POST))
    assert both[0] == pytest.approx(1.5)


def test_gap_between_obstacles():
    assert gap_between_m(BOX, POST) == pytest.approx(5.0 - 0.5 - 0.5, abs=0.02)
    assert gap_between_m(BOX, TILTED) == pytest.approx(5 - math.sqrt(2) - 1.0, abs=0.02)


def test_corners():
    np.testing.assert_allclose(
        box_corners_xy((0, 0), (2, 1), 0.0), [[1, 0.5], [-1, 0.5], [-1, -0.5], [1, -0.5]]
    )
    corners = footprint_corners_xy(np.array([1.0, 1.0, math.pi / 2]), 0.99, 0.67)
    np.testing.assert_allclose(corners[0], [1.0 - 0.335, 1.0 + 0.495])


def test_footprint_checker_matches_corner_sampling_brute_force():
    rng = np.random.default_rng(1)
    obstacles = (BOX, TILTED, POST)
    checker = FootprintCollisionChecker(obstacles, 0.99, 0.67, cell_m=1.0)
    for _ in range(800):
        pose = np.array([rng.uniform(-3, 8), rng.uniform(-3, 7), rng.uniform(-math.pi, math.pi)])
        # Brute force: dense samples over the footprint area vs every obstacle.
        u, v = np.meshgrid(np.linspace(-0.495, 0.495, 23), np.linspace(-0.335, 0.335, 17))
        c, s = math.cos(pose[2]), math.sin(pose[2])
        pts = np.column_stack(
            [pose[0] + c * u.ravel() - s * v.ravel(), pose[1] + s * u.ravel() + c * v.ravel()]
        )
        dist = distance_to_obstacles_m(pts, obstacles).min()
        if dist < 1e-9:
            assert checker.collides(*pose), pose
        elif dist > 0.05:
            assert not checker.collides(*pose), pose


def test_padding_grows_the_footprint():
    tight = FootprintCollisionChecker((BOX,), 0.99, 0.67)
    padded = FootprintCollisionChecker((BOX,), 0.99, 0.67, padding_m=0.2)
    pose = (1.0 + 0.495 + 0.1, 0.0, 0.0)  # rear 0.1 m from the box's +x face
    assert not tight.collides(*pose) and padded.collides(*pose)
    assert tight.first_hit(0.0, 0.0, 0.0) == 0


def test_sample_spawn_points_lie_in_regions():
    world = load_world("urban_test")
    pts = sample_spawn_points(world, np.random.default_rng(0), 500)
    inside = np.zeros(len(pts), dtype=bool)
    for r in world.spawn_regions:
        inside |= np.all((pts >= r.min_xy_m) & (pts <= r.max_xy_m), axis=1)
    assert pts.shape == (500, 2) and inside.all()


def test_footprint_test_matches_the_reference_checker() -> None:
    from oracles.kinematics import ReferenceFootprintChecker

    world = load_world("urban_train")
    checker = FootprintCollisionChecker.for_world(world, 0.99, 0.67)
    reference = ReferenceFootprintChecker(world.obstacles, 0.99, 0.67)
    rng = np.random.default_rng(0)
    width, depth = world.size_xy_m
    hits = 0
    for _ in range(20_000):
        x, y, yaw = rng.uniform(-1, width + 1), rng.uniform(-1, depth + 1), rng.uniform(-4, 4)
        expected = reference.first_hit(x, y, yaw)
        assert checker.first_hit(x, y, yaw) == expected, (x, y, yaw)
        hits += expected >= 0
    assert 1_000 < hits < 19_000  # both outcomes exercised
