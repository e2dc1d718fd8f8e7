"""Lidar and semantic sensing in pybullet: angle convention, ranges, occlusion, noise."""

import math

import numpy as np
import pytest

from bcnav_pipeline.config import SimParams
from bcnav_pipeline.sim import Simulation
from bcnav_pipeline.worlds import World


def _world(obstacles, size=(40.0, 40.0), targets=("target",)):
    extra = (
        []
        if any(o["label"] in targets for o in obstacles)
        else [{"name": "far_target", "label": "target", "center_xy_m": [39.0, 39.0], "size_xy_m": [0.5, 0.5]}]
    )
    return World.model_validate(
        {
            "name": "t",
            "size_xy_m": size,
            "obstacles": obstacles + extra,
            "target_labels": list(targets),
            "tasks": {},
            "spawn_regions": [],
        }
    )


def _box(name, label, x, y, sx=1.0, sy=1.0, yaw=0.0):
    return {
        "name": name,
        "label": label,
        "center_xy_m": [x, y],
        "size_xy_m": [sx, sy],
        "yaw_rad": yaw,
        "height_m": 1.5,
    }


@pytest.fixture
def params():
    return SimParams()


def test_obstacle_ahead_shows_in_beam_0(params):
    # Robot at (10, 10) facing +y; a box whose near face is 3 m ahead.
    world = _world([_box("ahead", "crate", 10.0, 13.5)])
    with Simulation(world, params) as sim:
        sim.set_pose(10.0, 10.0, math.pi / 2)
        scan = sim.scan()
    assert scan.lidar_m.shape == (72,) and scan.lidar_m.dtype == np.float32
    assert scan.lidar_m[0] == pytest.approx(3.0, abs=1e-3)
    assert int(np.argmin(scan.lidar_m)) == 0
    assert scan.lidar_m[18] == pytest.approx(params.lidar.max_range_m)  # nothing on the left
    assert scan.semantic.sum() == 0  # not a target


def test_left_is_beam_18_and_right_is_beam_54(params):
    # Robot facing +x at (10, 10): left is +y, right is -y.
    world = _world([_box("left", "crate", 10.0, 12.5), _box("right", "crate", 10.0, 5.5)])
    with Simulation(world, params) as sim:
        sim.set_pose(10.0, 10.0, 0.0)
        scan = sim.scan()
    assert scan.lidar_m[18] == pytest.approx(2.0, abs=1e-3)
    assert scan.lidar_m[54] == pytest.approx(4.0, abs=1e-3)
    assert scan.lidar_m[0] == pytest.approx(params.lidar.max_range_m)
    # A beam 5 deg CCW of "left" still sees the box face (2 / cos 5 deg).
    assert scan.lidar_m[19] == pytest.approx(2.0 / math.cos(math.radians(5)), abs=1e-3)


def test_lidar_ranges_are_exact_at_oblique_angles(params):
    world = _world([_box("wall", "wall", 15.0, 10.0, sx=1.0, sy=20.0)])  # face at x = 14.5
    with Simulation(world, params) as sim:
        sim.set_pose(10.0, 10.0, 0.0)
        scan = sim.scan()
    for beam in (0, 3, 6, 9, 66, 63):
        angle = math.radians(beam * 5)
        expected = min(4.5 / math.cos(angle), params.lidar.max_range_m)
        assert scan.lidar_m[beam] == pytest.approx(expected, abs=1e-3), beam


def test_semantic_target_ahead_and_left(params):
    world = _world([_box("t_ahead", "target", 14.0, 10.0), _box("t_left", "target", 10.0, 14.0)])
    with Simulation(world, params) as sim:
        sim.set_pose(10.0, 10.0, 0.0)
        scan = sim.scan()
    assert scan.semantic.dtype == np.float32 and scan.semantic.shape == (72,)
    seen = set(np.flatnonzero(scan.semantic).tolist())
    assert 0 in seen and 18 in seen
    assert 36 not in seen and 54 not in seen
    # A 1 m box 3.5 m away subtends about 16 deg: a handful of segments, not half the circle.
    assert 4 <= len(seen) <= 14


def test_semantic_ignores_non_targets(params):
    world = _world([_box("crate", "crate", 14.0, 10.0)])
    with Simulation(world, params) as sim:
        sim.set_pose(10.0, 10.0, 0.0)
        scan = sim.scan()
    assert scan.semantic.sum() == 0.0
    assert scan.lidar_m[0] == pytest.approx(3.5, abs=1e-3)


def test_target_hidden_behind_a_wall_does_not_show(params):
    hidden = [_box("wall", "wall", 13.0, 10.0, sx=0.3, sy=6.0), _box("t", "target", 16.0, 10.0)]
    with Simulation(_world(hidden), params) as sim:
        sim.set_pose(10.0, 10.0, 0.0)
        scan = sim.scan()
    assert scan.semantic.sum() == 0.0
    assert scan.lidar_m[0] == pytest.approx(2.85, abs=1e-3)
    # The same target without the wall is seen.
    with Simulation(_world(hidden[1:]), params) as sim:
        sim.set_pose(10.0, 10.0, 0.0)
        assert sim.scan().semantic[0] == 1.0


def test_semantic_range_limit(params):
    world = _world([_box("t", "target", 21.0, 10.0)])  # 10.5 m away, beyond 10 m
    with Simulation(world, params) as sim:
        sim.set_pose(10.0, 10.0, 0.0)
        assert sim.scan().semantic.sum() == 0.0


def test_semantic_follows_robot_heading(params):
    world = _world([_box("t", "target", 14.0, 10.0)])  # east of the robot
    with Simulation(world, params) as sim:
        sim.set_pose(10.0, 10.0, -math.pi / 2)  # facing south: east is on the left
        scan = sim.scan()
    assert scan.semantic[18] == 1.0 and scan.semantic[0] == 0.0


def test_lidar_noise_seeded_and_misses_stay_at_max_range(params):
    world = _world([_box("ahead", "crate", 14.0, 10.0, sy=10.0)])
    with Simulation(world, params, seed=3) as sim:
        sim.set_pose(10.0, 10.0, 0.0)
        clean = sim.scan()
        a = sim.scan(lidar_noise_std_m=0.05, rng=np.random.default_rng(7))
        b = sim.scan(lidar_noise_std_m=0.05, rng=np.random.default_rng(7))
        own = sim.scan(lidar_noise_std_m=0.05)
    np.testing.assert_array_equal(a.lidar_m, b.lidar_m)
    hit = clean.lidar_m < params.lidar.max_range_m
    assert hit.sum() > 5
    diff = (a.lidar_m - clean.lidar_m)[hit]
    assert 0.01 < float(np.std(diff)) < 0.12
    np.testing.assert_array_equal(a.lidar_m[~hit], clean.lidar_m[~hit])
    assert not np.array_equal(own.lidar_m, clean.lidar_m)
    assert float(a.lidar_m.max()) <= params.lidar.max_range_m


def test_a_scan_from_a_given_pose_is_the_scan_of_the_robot_there():
    from bcnav_pipeline.worlds import load_world

    world = load_world("urban_train")
    task = world.tasks[min(world.tasks_of_kind("eval"))]
    with Simulation(world, SimParams()) as sim:
        sim.set_pose(*task.start_xy_m, task.start_yaw_rad)
        there = sim.pose
        at_robot = sim.scan(lidar_noise_std_m=0.02, rng=np.random.default_rng(5))
        sim.set_pose(there[0] + 3.0, there[1], there[2] + 1.0)
        moved = sim.pose
        from_pose = sim.scan(lidar_noise_std_m=0.02, rng=np.random.default_rng(5), pose=there)
        assert sim.pose.tobytes() == moved.tobytes()  # the robot stayed where it was
        assert sim.scan().lidar_m.tobytes() != from_pose.lidar_m.tobytes()
    assert from_pose.lidar_m.tobytes() == at_robot.lidar_m.tobytes()
    assert from_pose.semantic.tobytes() == at_robot.semantic.tobytes()


def test_lidar_only_scan_is_the_full_scans_lidar_with_the_same_noise():
    from bcnav_pipeline.worlds import load_world

    world = load_world("urban_train")
    task = world.tasks[min(world.tasks_of_kind("eval"))]
    with Simulation(world, SimParams()) as sim:
        sim.set_pose(*task.start_xy_m, task.start_yaw_rad + 0.3)
        full = sim.scan(lidar_noise_std_m=0.02, rng=np.random.default_rng(5))
        lidar_only = sim.scan(lidar_noise_std_m=0.02, rng=np.random.default_rng(5), semantic=False)
    assert lidar_only.semantic is None
    assert lidar_only.lidar_m.tobytes() == full.lidar_m.tobytes()
    assert full.semantic is not None and full.semantic.shape == (72,)


def test_scan_in_a_builtin_world_sees_the_blue_box():
    from bcnav_pipeline.worlds import load_world

    world = load_world("simple_train")
    with Simulation(world, SimParams()) as sim:
        sim.set_pose(5.0, 1.5, math.pi / 2)
        scan = sim.scan()
    # The blue box (y = 5.0) is 3.5 m ahead of the start (y = 1.5) and target-labelled.
    assert scan.lidar_m[0] == pytest.approx(3.5, abs=1e-2)
    assert scan.semantic[0] == 1.0


def test_ray_layout_covers_every_segment_from_the_corner_cameras(params):
    from bcnav_pipeline.sim.sensors import build_ray_layout, camera_positions_xy

    layout = build_ray_layout(params.lidar, params.semantic, params.robot)
    k = params.semantic.rays_per_segment
    assert layout.num_beams == 72
    counts = np.bincount(layout.semantic_segment, minlength=72)
    # 120 deg cameras on the diagonals: segments within 15 deg of a side seam are seen twice.
    assert counts.min() == k and counts.max() == 2 * k
    assert set(counts[[0, 18, 36, 54]]) == {2 * k} and counts[9] == k
    semantic_origins = layout.origins[layout.num_beams :, :2]
    corners = {tuple(c) for c in camera_positions_xy(params.robot).round(6)}
    assert {tuple(o) for o in semantic_origins.round(6)} == corners
    np.testing.assert_allclose(layout.origins[:72, :2], 0.0)


def _world_frame_rays(layout, x, y, yaw):
    """Each ray's world-frame start and end: the robot-frame points rotated and shifted."""
    c, s = math.cos(yaw), math.sin(yaw)
    rot_t = np.array([[c, s], [-s, c]])
    ends = layout.origins + layout.directions * layout.lengths_m[:, None]
    starts = np.column_stack([layout.origins[:, :2] @ rot_t + (x, y), layout.origins[:, 2]])
    ends = np.column_stack([ends[:, :2] @ rot_t + (x, y), ends[:, 2]])
    return starts.tolist(), ends.tolist()


@pytest.mark.parametrize("world_name", ["simple_train", "urban_test"])
def test_rays_cast_from_the_sensor_frame_read_as_world_frame_rays(world_name):
    """The scan casts the robot-frame rays relative to a body at the robot's pose; the ranges
    and the semantic vector are bit for bit those of the same rays turned into world points
    here, at random poses (walls included)."""
    import pybullet as p

    from bcnav_pipeline.sim.scene import WORLD_GROUP
    from bcnav_pipeline.worlds import load_world

    from bcnav_pipeline.sim.sensors import RayCaster, build_ray_layout

    world = load_world(world_name)
    rng = np.random.default_rng(0)
    width_m, depth_m = world.size_xy_m
    params = SimParams()
    layout = build_ray_layout(params.lidar, params.semantic, params.robot)
    caster, hit_any = RayCaster(layout, params.lidar.max_range_m), 0
    starts, ends = caster.robot_frame_rays()
    assert len(starts) == len(ends) == layout.num_rays
    assert [len(rays) for rays in caster.robot_frame_rays(lidar_only=True)] == [72, 72]
    with Simulation(world, params) as sim:
        for x, y, yaw in zip(rng.uniform(0, width_m, 150), rng.uniform(0, depth_m, 150),
                             rng.uniform(-math.pi, math.pi, 150)):
            sim.set_pose(float(x), float(y), float(yaw))
            scan = sim.scan(lidar_noise_std_m=0.0)
            hits = p.rayTestBatch(*_world_frame_rays(layout, *sim.pose),
                                  collisionFilterMask=WORLD_GROUP, physicsClientId=sim.client_id)
            reference = caster.readout(hits, sim.scene.is_target_lut)
            assert scan.lidar_m.tobytes() == reference.lidar_m.tobytes()
            assert scan.semantic.tobytes() == reference.semantic.tobytes()
            hit_any += int((scan.lidar_m < sim.params.lidar.max_range_m).sum())
    assert hit_any > 1000  # the poses saw obstacles, not only open space


def test_readout_converts_hits_to_ranges_targets_and_seeded_noise(params):
    from bcnav_pipeline.sim.sensors import RayCaster, build_ray_layout

    layout = build_ray_layout(params.lidar, params.semantic, params.robot)
    caster = RayCaster(layout, params.lidar.max_range_m)
    nb, n = layout.num_beams, layout.num_rays
    rng = np.random.default_rng(1)
    uids = rng.integers(-1, 3, n)
    fractions = np.where(uids >= 0, rng.uniform(0.0, 1.0, n), 1.0)
    hits = tuple((int(u), -1, float(f), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)) for u, f in zip(uids, fractions))
    lut = np.array([False, False, True, False])  # uid 1 is a target (index uid + 1)
    scan = caster.readout(hits, lut, 0.5, np.random.default_rng(9))
    lidar = fractions[:nb] * params.lidar.max_range_m
    hit = uids[:nb] >= 0
    lidar[hit] += np.random.default_rng(9).normal(0.0, 0.5, int(hit.sum()))
    expected = np.clip(lidar, 0.0, params.lidar.max_range_m).astype(np.float32)
    assert scan.lidar_m.dtype == np.float32 and scan.lidar_m.tobytes() == expected.tobytes()
    segments = set(layout.semantic_segment[uids[nb:] == 1].tolist())
    assert set(np.flatnonzero(scan.semantic).tolist()) == segments and scan.semantic.dtype == np.float32
    clean = caster.readout(hits, lut)
    assert clean.lidar_m.tobytes() == (fractions[:nb] * params.lidar.max_range_m).astype(np.float32).tobytes()


def test_readout_gives_the_numpy_references_bytes(params):
    from oracles.scan_readout import reference_readout

    from bcnav_pipeline.sim import sensors

    layout = sensors.build_ray_layout(params.lidar, params.semantic, params.robot)
    caster = sensors.RayCaster(layout, params.lidar.max_range_m)
    rng = np.random.default_rng(4)
    uids = rng.integers(-1, 4, layout.num_rays)
    fractions = np.where(uids >= 0, rng.uniform(0.0, 1.0, layout.num_rays), 1.0)
    hits = tuple((int(u), -1, float(f), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0))
                 for u, f in zip(uids, fractions))
    lut = np.array([False, True, False, True, False])
    cases = [(hits, 0.7, 2), (hits[:layout.num_beams], 0.7, 2), (hits, 0.0, None)]
    for case_hits, noise, seed in cases:
        def rng_of(seed=seed):
            return None if seed is None else np.random.default_rng(seed)

        got = caster.readout(case_hits, lut, noise, rng_of())
        expected = reference_readout(layout, params.lidar.max_range_m, case_hits, lut, noise,
                                     rng_of())
        assert got.lidar_m.dtype == np.float32 and got.lidar_m.tobytes() == expected.lidar_m.tobytes()
        assert (got.semantic is None) == (expected.semantic is None)
        if got.semantic is not None:
            assert got.semantic.tobytes() == expected.semantic.tobytes()
    noisy = caster.readout(hits, lut, 0.7, np.random.default_rng(2))
    assert 0.0 in noisy.lidar_m or params.lidar.max_range_m in noisy.lidar_m  # clipped
    assert caster.readout(hits[:layout.num_beams], lut).semantic is None
