"""The robot bodies: a footprint box for kinematic mode and the Husky URDF for dynamic mode."""

from __future__ import annotations

import contextlib
import math
import os
import sys
from collections.abc import Iterator

import pybullet as p
import pybullet_data

from bcnav_pipeline.config import DynamicParams, RobotParams
from bcnav_pipeline.sim.scene import (
    GROUND_GROUP,
    ROBOT_GROUP,
    SHADOW_Z_M,
    SOLID_GROUP,
    WORLD_GROUP,
    yaw_quaternion,
)

HUSKY_URDF = "husky/husky.urdf"
WHEEL_JOINTS_LEFT = ("front_left_wheel", "rear_left_wheel")
WHEEL_JOINTS_RIGHT = ("front_right_wheel", "rear_right_wheel")
PARK_Z_M = SHADOW_Z_M - 100.0  # where the footprint box waits between queries


def create_footprint_box(robot: RobotParams, client_id: int) -> int:
    """A static box of the Husky's size for pybullet footprint queries against the solid
    shadow layer (see scene.py); parked out of reach between queries."""
    shape = p.createCollisionShape(
        p.GEOM_BOX,
        halfExtents=[robot.length_m / 2, robot.width_m / 2, robot.height_m / 2],
        physicsClientId=client_id,
    )
    body = p.createMultiBody(0.0, shape, basePosition=[0, 0, PARK_Z_M], physicsClientId=client_id)
    p.setCollisionFilterGroupMask(body, -1, ROBOT_GROUP, SOLID_GROUP, physicsClientId=client_id)
    return body


@contextlib.contextmanager
def _quiet_c_stdout() -> Iterator[None]:
    """Silence pybullet's C-level URDF importer warnings (missing inertials of dummy links)."""
    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # captured / redirected stdout
        yield
        return
    sys.stdout.flush()
    saved = os.dup(fd)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, fd)
        yield
    finally:
        os.dup2(saved, fd)
        os.close(saved)
        os.close(devnull)


class HuskyDriver:
    """The Husky URDF on a ground plane, driven by wheel velocity control (skid steer)."""

    def __init__(self, params: DynamicParams, control_rate_hz: float, client_id: int) -> None:
        self.params = params
        self.client_id = client_id
        p.setAdditionalSearchPath(pybullet_data.getDataPath(), physicsClientId=client_id)
        p.setGravity(0, 0, -9.81, physicsClientId=client_id)
        p.setTimeStep(1.0 / params.physics_rate_hz, physicsClientId=client_id)
        self.substeps = max(1, round(params.physics_rate_hz / control_rate_hz))
        plane_shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=client_id)
        self.ground = p.createMultiBody(0.0, plane_shape, physicsClientId=client_id)
        p.setCollisionFilterGroupMask(self.ground, -1, GROUND_GROUP, ROBOT_GROUP, physicsClientId=client_id)
        with _quiet_c_stdout():
            self.body = p.loadURDF(HUSKY_URDF, [0, 0, 0.02], physicsClientId=client_id)
        names = {
            p.getJointInfo(self.body, j, physicsClientId=client_id)[1].decode(): j
            for j in range(p.getNumJoints(self.body, physicsClientId=client_id))
        }
        self.left = [names[n] for n in WHEEL_JOINTS_LEFT]
        self.right = [names[n] for n in WHEEL_JOINTS_RIGHT]
        for link in range(-1, p.getNumJoints(self.body, physicsClientId=client_id)):
            p.setCollisionFilterGroupMask(
                self.body, link, ROBOT_GROUP, WORLD_GROUP | GROUND_GROUP, physicsClientId=client_id
            )

    def set_pose(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        p.resetBasePositionAndOrientation(
            self.body, [x_m, y_m, 0.02], yaw_quaternion(yaw_rad), physicsClientId=self.client_id
        )
        p.resetBaseVelocity(self.body, [0, 0, 0], [0, 0, 0], physicsClientId=self.client_id)
        for j in self.left + self.right:
            p.resetJointState(self.body, j, 0.0, 0.0, physicsClientId=self.client_id)

    def pose(self) -> tuple[float, float, float]:
        pos, orn = p.getBasePositionAndOrientation(self.body, physicsClientId=self.client_id)
        x, y, z, w = orn
        yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        return pos[0], pos[1], yaw

    def step(self, v_mps: float, omega_radps: float, obstacle_ids: set[int]) -> bool:
        """Drive one control period; True if the robot touched an obstacle during it."""
        half_track = self.params.track_width_m / 2.0
        radius = self.params.wheel_radius_m
        left = (v_mps - omega_radps * half_track) / radius
        right = (v_mps + omega_radps * half_track) / radius
        joints = self.left + self.right
        p.setJointMotorControlArray(
            self.body,
            joints,
            p.VELOCITY_CONTROL,
            targetVelocities=[left, left, right, right],
            forces=[self.params.wheel_max_torque_nm] * 4,
            physicsClientId=self.client_id,
        )
        collided = False
        for _ in range(self.substeps):
            p.stepSimulation(physicsClientId=self.client_id)
            if not collided:
                collided = self.touching(obstacle_ids)
        return collided

    def touching(self, obstacle_ids: set[int]) -> bool:
        contacts = p.getContactPoints(bodyA=self.body, physicsClientId=self.client_id)
        return any(c[2] in obstacle_ids for c in contacts)
