"""The four built-in worlds match the paper's scenes and are navigable by a Husky."""

import itertools

import numpy as np
import pytest
from scipy import ndimage

from bcnav_pipeline.worlds import list_worlds, load_world
from bcnav_pipeline.worlds.geometry import closest_points_xy, distance_to_obstacles_m

SIZES = {
    "simple_train": (10.0, 12.0),
    "simple_test": (21.0, 17.0),
    "urban_train": (62.0, 31.0),
    "urban_test": (48.0, 21.0),
}
# Robot centre must keep this far from any obstacle at spawn points, task starts and goals:
# the Husky's circumscribed radius (0.60 m) plus 0.4 m.
MIN_CLEARANCE_M = 1.0
# Free space for connectivity: inscribed half-width 0.335 m + 0.55 m inflation.
CONNECT_CLEARANCE_M = 0.885
MIN_PASSAGE_M = 2.5


@pytest.fixture(params=sorted(SIZES))
def world(request):
    return load_world(request.param)


def test_all_builtin_worlds_listed():
    assert set(SIZES) <= set(list_worlds())


def test_size_labels_and_perimeter(world):
    assert world.size_xy_m == SIZES[world.name]
    labels = {o.label for o in world.obstacles}
    assert "wall" in labels
    assert world.target_labels and set(world.target_labels) <= labels
    width, depth = world.size_xy_m
    walls = [o for o in world.obstacles if o.label == "wall"]
    edges = np.array([[0.0, depth / 2], [width, depth / 2], [width / 2, 0.0], [width / 2, depth]])
    assert distance_to_obstacles_m(edges, tuple(walls)).max() < 0.25


def test_scene_contents_match_paper(world):
    labels = {o.label for o in world.obstacles}
    if world.name.startswith("simple"):
        assert {"blue_box", "brick_wall", "jersey_barrier"} <= labels
        assert world.target_labels == ("blue_box",)
    else:
        assert {"crate_orange", "crate_red", "building", "lamp_post"} <= labels
        assert world.target_labels == ("crate_orange",)


def test_tasks(world):
    evals = world.tasks_of_kind("eval")
    humans = world.tasks_of_kind("human")
    assert len(evals) == 3
    assert len(humans) == (3 if world.name.endswith("_train") else 0)
    pairs = [(t.start_xy_m, t.goal_xy_m) for t in world.tasks.values()]
    assert len(set(pairs)) == len(pairs), "no task shared"
    for task_id, task in world.tasks.items():
        ends = np.stack([task.start_xy_m, task.goal_xy_m])
        assert distance_to_obstacles_m(ends, world.obstacles).min() >= MIN_CLEARANCE_M - 1e-9, task_id
        assert task.start_goal_distance_m() >= 6.0


def _plain_route(world, task):
    from bcnav_pipeline.config import Params
    from bcnav_pipeline.nav.stack import NavStack

    params = Params()
    planner = NavStack.build(world, params.nav, params.sim).global_planner
    return planner.plan(np.asarray(task.start_xy_m), np.asarray(task.goal_xy_m))


PASS_M = 1.0  # the ordinary route passes an obstacle within this (inflation is 0.55 m)


def test_every_task_passes_a_target_on_its_ordinary_route(world):
    targets = world.target_obstacles()
    for task_id, task in world.tasks.items():
        route = _plain_route(world, task)
        assert distance_to_obstacles_m(route, targets).min() < PASS_M, f"{world.name}.{task_id}"


def test_human_tasks_pass_unlabelled_obstacles_as_close_as_targets(world):
    """Issue 13: the human demonstrations pass ordinary obstacles as well as targets, at the
    same ordinary-route distance, so the label, not the place, explains the berth."""
    humans = world.tasks_of_kind("human")
    if not humans:
        pytest.skip("a test world has no human tasks")
    ordinary = tuple(o for o in world.obstacles
                     if o.label != "wall" and o.label not in world.target_labels)
    passing = [task_id for task_id, task in humans.items()
               if distance_to_obstacles_m(_plain_route(world, task), ordinary).min() < PASS_M]
    assert len(passing) >= 2, passing


def test_spawn_regions_are_free(world):
    assert len(world.spawn_regions) >= 4
    for region in world.spawn_regions:
        xs = np.linspace(region.min_xy_m[0], region.max_xy_m[0], 15)
        ys = np.linspace(region.min_xy_m[1], region.max_xy_m[1], 15)
        pts = np.array(list(itertools.product(xs, ys)))
        assert distance_to_obstacles_m(pts, world.obstacles).min() >= MIN_CLEARANCE_M - 1e-9, region


def test_passages_are_wide_or_closed(world):
    """Every open gap between two obstacles is either closed (< 0.35 m: no robot fits) or at
    least 2.5 m wide, so no narrow passage exists. A gap filled by a third obstacle (e.g. the
    middle crate of a row) is no passage."""
    narrow = []
    for a, b in itertools.combinations(world.obstacles, 2):
        gap, pa, pb = closest_points_xy(a, b)
        if 0.35 <= gap < MIN_PASSAGE_M - 0.02:
            others = tuple(o for o in world.obstacles if o is not a and o is not b)
            if distance_to_obstacles_m((pa + pb) / 2, others)[0] > 1e-6:
                narrow.append((a.name, b.name, round(gap, 2)))
    assert not narrow


def test_free_space_connects_every_spawn_region_and_task(world):
    res = 0.1
    width, depth = world.size_xy_m
    xs = np.arange(res / 2, width, res)
    ys = np.arange(res / 2, depth, res)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel()], axis=1)
    free = (distance_to_obstacles_m(pts, world.obstacles) > CONNECT_CLEARANCE_M).reshape(gx.shape)
    labels, _ = ndimage.label(free)

    def component(xy):
        i, j = int(xy[0] / res), int(xy[1] / res)
        return labels[i, j]

    points = [r.min_xy_m for r in world.spawn_regions] + [r.max_xy_m for r in world.spawn_regions]
    points += [t.start_xy_m for t in world.tasks.values()] + [t.goal_xy_m for t in world.tasks.values()]
    comps = {component(p) for p in points}
    assert 0 not in comps and len(comps) == 1, comps
