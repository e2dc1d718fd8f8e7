"""The berth metrics (bcnav_pipeline.evaluation.clearance): clearances and passing sides."""

from __future__ import annotations

import math

import numpy as np
import pytest

from bcnav_pipeline.evaluation import clearance
from bcnav_pipeline.worlds.model import Obstacle, SpawnRegion, World


def _box(name: str, label: str, x: float, y: float, size: float = 1.0) -> Obstacle:
    return Obstacle(name=name, label=label, center_xy_m=(x, y), size_xy_m=(size, size))


@pytest.fixture()
def world() -> World:
    return World(
        name="strip", size_xy_m=(20.0, 10.0),
        obstacles=(
            _box("wall", "wall", 10.0, 0.1, 0.2),
            _box("crate_a", "crate", 5.0, 5.0), _box("crate_b", "crate", 6.0, 5.0),
            _box("crate_c", "crate", 14.0, 5.0), _box("barrel", "barrel", 10.0, 5.0),
        ),
        target_labels=("crate",), tasks={}, spawn_regions=(SpawnRegion(min_xy_m=(0, 0), max_xy_m=(1, 1)),),
    )


def _line(y: float) -> np.ndarray:
    x = np.linspace(0.0, 20.0, 201)
    return np.stack([x, np.full_like(x, y)], axis=1)


def test_path_clearance_separates_targets_from_other_obstacles(world) -> None:
    c = clearance.path_clearance(world, _line(7.0))  # crates' top faces at y = 5.5
    assert c.target_m == pytest.approx(1.5)
    assert c.other_m == pytest.approx(1.5)  # the barrel, at the same distance
    below = clearance.path_clearance(world, _line(1.0))
    assert below.target_m == pytest.approx(3.5) and below.other_m == pytest.approx(0.8)


def test_a_world_without_targets_has_infinite_target_clearance(world) -> None:
    plain = world.model_copy(update={"target_labels": ()})
    assert math.isinf(clearance.path_clearance(plain, _line(7.0)).target_m)


def test_touching_targets_form_one_group_and_far_ones_do_not(world) -> None:
    groups = clearance.target_groups(world, robot_width_m=0.67)
    assert sorted(tuple(o.name for o in g) for g in groups) == [("crate_a", "crate_b"), ("crate_c",)]


def test_passing_side_is_left_positive_and_follows_the_direction(world) -> None:
    group = (world.obstacles[1],)
    assert clearance.passing_side(_line(3.0), group) == 1   # heading +x, crate above: left
    assert clearance.passing_side(_line(7.0), group) == -1
    assert clearance.passing_side(_line(3.0)[::-1], group) == -1  # heading -x: now on the right
    assert clearance.passing_side(np.zeros((3, 2)), group) == 0


def test_same_side_counts_only_the_groups_the_reference_passes(world) -> None:
    groups = clearance.target_groups(world, 0.67)
    reference = _line(3.0)  # passes both groups (2 m away), crates on its left
    passed = clearance.passed_groups(reference, groups)
    assert [side for _, side in passed] == [1, 1]
    # a path that swaps sides between the groups: over the first, under the second
    x = np.linspace(0.0, 20.0, 401)
    swap = np.stack([x, np.where(x < 10.0, 7.0, 3.0)], axis=1)
    assert clearance.same_side_counts(swap, passed) == (2, 1)
    assert clearance.same_side_counts(reference, passed) == (2, 2)
    far = clearance.passed_groups(_line(9.5), groups, pass_radius_m=3.0)
    assert far == []
