"""Building a World's obstacles as static pybullet bodies in one client."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pybullet as p

from bcnav_pipeline.worlds.model import Obstacle, World

# Every obstacle is two static bodies.
#
# * The world body, at z in [0, height]: a closed triangle-mesh prism of the obstacle's footprint,
#   in WORLD_GROUP. Sensor rays and the dynamic Husky's contacts use it (pybullet's ray test is
#   about twice as fast against a triangle mesh as against a box, and pybullet checks ray filter
#   masks only after the narrow phase, so no other body may share the rays' space).
# * The solid body, a primitive box / cylinder in SOLID_GROUP, in a shadow layer SHADOW_Z_M below
#   the world, where no ray goes. Only the pybullet footprint query
#   (Simulation.in_collision(method="pybullet")) uses it: a hollow mesh would miss a footprint
#   lying entirely inside an obstacle.
#
# pybullet ray callbacks carry filter group 1, so every body a ray may hit has bit 1 in its mask;
# robot bodies (ROBOT_GROUP) are never in a ray's mask, so the robot never sees itself.
SOLID_GROUP = 1
ROBOT_GROUP = 2
GROUND_GROUP = 4
WORLD_GROUP = 8
RAY_CALLBACK_GROUP = 1
SHADOW_Z_M = -1000.0
CYLINDER_SIDES = 24


def yaw_quaternion(yaw_rad: float) -> tuple[float, float, float, float]:
    return (0.0, 0.0, math.sin(yaw_rad / 2.0), math.cos(yaw_rad / 2.0))


@dataclass(frozen=True)
class Scene:
    """The pybullet bodies of a world: ``body_ids[i]`` (mesh, in the world) and
    ``solid_body_ids[i]`` (primitive, in the shadow layer) belong to ``world.obstacles[i]``.
    The look-up tables are indexed by ``world body uid + 1`` (index 0 = a ray that missed)."""

    body_ids: tuple[int, ...]
    solid_body_ids: tuple[int, ...]
    is_target_lut: np.ndarray  # bool: True where the body is target-labelled
    obstacle_index_lut: np.ndarray  # int: obstacle index of a world body, -1 if none


def prism_mesh(outline_xy: np.ndarray, height_m: float) -> tuple[list, list]:
    """Vertices and triangle indices of a closed vertical prism over a convex CCW outline,
    from z = -height/2 to +height/2 (body-centred)."""
    n = len(outline_xy)
    half = height_m / 2.0
    vertices = [[x, y, -half] for x, y in outline_xy] + [[x, y, half] for x, y in outline_xy]
    indices: list[int] = []
    for i in range(n):
        j = (i + 1) % n
        indices += [i, j, n + j, i, n + j, n + i]  # side
    for i in range(1, n - 1):
        indices += [0, i + 1, i]  # bottom
        indices += [n, n + i, n + i + 1]  # top
    return vertices, indices


def _outline_local_xy(obstacle: Obstacle) -> np.ndarray:
    if obstacle.shape == "cylinder":
        assert obstacle.radius_m is not None
        # Circumscribe the circle so the polygon's inscribed circle is the obstacle.
        r = obstacle.radius_m / math.cos(math.pi / CYLINDER_SIDES)
        a = np.arange(CYLINDER_SIDES) * (2 * math.pi / CYLINDER_SIDES)
        return np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    hx, hy = obstacle.half_extents_xy_m()
    return np.array([[hx, -hy], [hx, hy], [-hx, hy], [-hx, -hy]])


def build_scene(world: World, client_id: int) -> Scene:
    """Create the world body and the solid shadow body of every obstacle."""
    body_ids, solid_ids = [], []
    for obstacle in world.obstacles:
        half_h = obstacle.height_m / 2.0
        x, y = obstacle.center_xy_m
        orientation = yaw_quaternion(obstacle.yaw_rad)
        vertices, indices = prism_mesh(_outline_local_xy(obstacle), obstacle.height_m)
        mesh = p.createCollisionShape(
            p.GEOM_MESH, vertices=vertices, indices=indices, physicsClientId=client_id
        )
        body = p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=mesh,
            basePosition=[x, y, half_h],
            baseOrientation=orientation,
            physicsClientId=client_id,
        )
        p.setCollisionFilterGroupMask(
            body, -1, WORLD_GROUP, RAY_CALLBACK_GROUP | ROBOT_GROUP, physicsClientId=client_id
        )
        if obstacle.shape == "cylinder":
            shape = p.createCollisionShape(
                p.GEOM_CYLINDER,
                radius=obstacle.radius_m,
                height=obstacle.height_m,
                physicsClientId=client_id,
            )
        else:
            hx, hy = obstacle.half_extents_xy_m()
            shape = p.createCollisionShape(
                p.GEOM_BOX, halfExtents=[hx, hy, half_h], physicsClientId=client_id
            )
        solid = p.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=shape,
            basePosition=[x, y, SHADOW_Z_M + half_h],
            baseOrientation=orientation,
            physicsClientId=client_id,
        )
        p.setCollisionFilterGroupMask(solid, -1, SOLID_GROUP, ROBOT_GROUP, physicsClientId=client_id)
        body_ids.append(body)
        solid_ids.append(solid)
    # Room for the bodies created after the obstacles (robot, ground): they map to 'no target'.
    size = max(body_ids + solid_ids, default=0) + 2 + 16
    is_target = np.zeros(size, dtype=bool)
    index_lut = np.full(size, -1, dtype=np.int64)
    targets = set(world.target_labels)
    for index, (body, obstacle) in enumerate(zip(body_ids, world.obstacles)):
        is_target[body + 1] = obstacle.label in targets
        index_lut[body + 1] = index
    return Scene(tuple(body_ids), tuple(solid_ids), is_target, index_lut)
