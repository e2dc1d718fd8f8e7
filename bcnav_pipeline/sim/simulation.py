"""One simulated world with a Husky-sized robot in its own pybullet DIRECT client."""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Self

import numpy as np
import pybullet as p

from bcnav_pipeline.config import SimParams
from bcnav_pipeline.sim.kinematic import KinematicModel, kinematic_step_of_fields, model_fields
from bcnav_pipeline.sim.robot import PARK_Z_M, HuskyDriver, create_footprint_box
from bcnav_pipeline.sim.scene import SHADOW_Z_M, WORLD_GROUP, build_scene, yaw_quaternion
from bcnav_pipeline.sim.sensors import RayCaster, Scan, build_ray_layout
from bcnav_pipeline.worlds.geometry import FootprintCollisionChecker
from bcnav_pipeline.worlds.model import World

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class StepResult:
    """What one control period did."""

    pose: np.ndarray  # (3,) x [m], y [m], yaw [rad] after the step
    collided: bool  # the step ran into an obstacle (kinematic: the pose was not advanced)


def _wrap(angle_rad: float) -> float:
    return math.atan2(math.sin(angle_rad), math.cos(angle_rad))


class Simulation:
    """A world, a robot and its sensors. Use as a context manager or call :meth:`close`.

    Motion models (``params.motion_model``):

    * ``kinematic`` (default): exact unicycle integration over one control period with (v, omega)
      clipped to the robot's limits, then a 2-D footprint collision test against every obstacle
      footprint (:class:`FootprintCollisionChecker`), compiled
      (:func:`~bcnav_pipeline.sim.kinematic.kinematic_step`, which the compiled drive loop runs
      too). A colliding step leaves the pose where it was and reports ``collided=True``.
    * ``dynamic``: the ``husky/husky.urdf`` from pybullet_data on a ground plane, its four
      wheels under velocity control for the clipped (v, omega) (skid steer, see
      ``DynamicParams.track_width_m``), ``physics_rate_hz / control_rate_hz`` physics steps per
      control period; ``collided`` is any contact between the Husky and an obstacle during the
      period, and the pose is wherever the physics left the robot.

    Sensors: :meth:`scan` casts the 72 lidar beams and the semantic cameras' rays (see
    :mod:`bcnav_pipeline.sim.sensors`) in one ``rayTestBatch``. ``seed`` seeds ``self.rng``,
    the default generator of lidar noise.
    """

    def __init__(self, world: World, params: SimParams, seed: int | None = None) -> None:
        self.world = world
        self.params = params
        self.rng = np.random.default_rng(seed)
        self.dt_s = 1.0 / params.control_rate_hz
        self.client_id = p.connect(p.DIRECT)
        self._closed = False
        self.scene = build_scene(world, self.client_id)
        self._obstacle_ids = set(self.scene.body_ids)
        self._solid_ids = set(self.scene.solid_body_ids)
        robot = params.robot
        self.checker = FootprintCollisionChecker.for_world(world, robot.length_m, robot.width_m)
        self._footprint_box = create_footprint_box(robot, self.client_id)
        self._husky: HuskyDriver | None = None
        if params.motion_model == "dynamic":
            self._husky = HuskyDriver(params.dynamic, params.control_rate_hz, self.client_id)
        self._caster = RayCaster(
            build_ray_layout(params.lidar, params.semantic, robot), params.lidar.max_range_m
        )
        self._pose = (0.0, 0.0, 0.0)
        # the rays are cast relative to this body (no shape: nothing hits it), moved to the
        # robot's pose before a scan
        self._sensor_frame = p.createMultiBody(0.0, -1, basePosition=[0.0, 0.0, 0.0],
                                               physicsClientId=self.client_id)
        self._sensor_frame_pose: tuple[float, float, float] | None = None
        self._kinematic_model = KinematicModel(
            dt_s=float(self.dt_s), max_reverse_speed_mps=float(robot.max_reverse_speed_mps),
            max_speed_mps=float(robot.max_speed_mps),
            max_yaw_rate_radps=float(robot.max_yaw_rate_radps), checker=self.checker.arrays)
        self._kinematic_fields = model_fields(self._kinematic_model)
        log.debug("simulation of %s in client %d (%s)", world.name, self.client_id, params.motion_model)

    # -- pose -------------------------------------------------------------------------------

    def set_pose(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        """Teleport the robot (at rest) to a pose in the world frame."""
        self._pose = (float(x_m), float(y_m), _wrap(float(yaw_rad)))
        if self._husky is not None:
            self._husky.set_pose(*self._pose)

    @property
    def pose(self) -> np.ndarray:
        """(3,) x [m], y [m], yaw [rad] in (-pi, pi]."""
        return np.array(self._pose)

    # -- motion -----------------------------------------------------------------------------

    def step(self, v_mps: float, omega_radps: float) -> StepResult:
        """Advance one control period (1 / control_rate_hz) with commanded (v, omega)."""
        if self._husky is not None:
            robot = self.params.robot
            v = min(max(float(v_mps), -robot.max_reverse_speed_mps), robot.max_speed_mps)
            w = min(max(float(omega_radps), -robot.max_yaw_rate_radps), robot.max_yaw_rate_radps)
            collided = self._husky.step(v, w, self._obstacle_ids)
            self._pose = self._husky.pose()
            return StepResult(np.array(self._pose), collided)
        x, y, yaw = self._pose
        nx, ny, nyaw, collided = kinematic_step_of_fields(x, y, yaw, float(v_mps),
                                                          float(omega_radps),
                                                          *self._kinematic_fields)
        self._pose = (nx, ny, nyaw)
        return StepResult(np.array(self._pose), collided)

    def kinematic_model(self) -> KinematicModel | None:
        """The kinematic motion model :meth:`step` runs (for compiled rollouts,
        :func:`bcnav_pipeline.nav.drive.drive_to_waypoint`); None for the dynamic model."""
        return None if self._husky is not None else self._kinematic_model

    def adopt_pose(self, pose: np.ndarray) -> None:
        """Take over the pose a compiled kinematic loop ended at (already wrapped, so unlike
        :meth:`set_pose` it is stored exactly)."""
        if self._husky is not None:
            raise RuntimeError("adopt_pose is for the kinematic motion model")
        self._pose = (float(pose[0]), float(pose[1]), float(pose[2]))

    def in_collision(self, pose: np.ndarray | None = None, method: str = "geometric") -> bool:
        """Does the robot footprint at ``pose`` (default: the current pose) touch any obstacle
        or wall? ``method='pybullet'`` asks pybullet's narrow phase with a Husky-sized box
        instead of the 2-D test (slower; the two agree away from contact within ~1 cm)."""
        x, y, yaw = self._pose if pose is None else (float(v) for v in pose)
        if method == "geometric":
            return self.checker.collides(x, y, yaw)
        if method != "pybullet":
            raise ValueError(f"unknown collision method {method!r}; use 'geometric' or 'pybullet'")
        return self._pybullet_collides(x, y, yaw)

    def _pybullet_collides(self, x: float, y: float, yaw: float) -> bool:
        cid, box = self.client_id, self._footprint_box
        half_h = self.params.robot.height_m / 2.0
        p.resetBasePositionAndOrientation(
            box, [x, y, SHADOW_Z_M + half_h + 0.01], yaw_quaternion(yaw), physicsClientId=cid
        )
        try:
            lo, hi = p.getAABB(box, physicsClientId=cid)
            nearby = p.getOverlappingObjects(lo, hi, physicsClientId=cid) or ()
            for body, _link in nearby:
                if body in self._solid_ids and p.getClosestPoints(box, body, 0.0, physicsClientId=cid):
                    return True
            return False
        finally:
            p.resetBasePositionAndOrientation(box, [0, 0, PARK_Z_M], [0, 0, 0, 1], physicsClientId=cid)

    # -- sensing ----------------------------------------------------------------------------

    def scan(self, lidar_noise_std_m: float | None = None, rng: np.random.Generator | None = None,
             semantic: bool = True, pose: np.ndarray | None = None) -> Scan:
        """Lidar and semantic vector at the current pose, from one ``rayTestBatch`` call.

        ``lidar_noise_std_m`` defaults to ``params.lidar.noise_std_m``; Gaussian noise is added
        to beams that hit something (misses read exactly the max range), then clipped to
        ``[0, max_range]``. ``rng`` defaults to the simulation's own seeded generator.
        ``semantic=False`` casts the lidar beams only (a quarter of the rays; the lidar and the
        noise drawn are the same) and returns ``semantic=None``. ``pose`` scans from that pose
        ``(x, y, yaw)`` instead of the robot's, without moving the robot (a scan depends on the
        pose alone: the rays see the world, never the robot).
        """
        noise = self.params.lidar.noise_std_m if lidar_noise_std_m is None else lidar_noise_std_m
        cid = self.client_id
        at = self._pose if pose is None else (float(pose[0]), float(pose[1]), float(pose[2]))
        if self._sensor_frame_pose != at:
            x, y, yaw = at
            p.resetBasePositionAndOrientation(self._sensor_frame, [x, y, 0.0], yaw_quaternion(yaw),
                                              physicsClientId=cid)
            self._sensor_frame_pose = at
        starts, ends = self._caster.robot_frame_rays(lidar_only=not semantic)
        hits = p.rayTestBatch(starts, ends, parentObjectUniqueId=self._sensor_frame,
                              parentLinkIndex=-1, collisionFilterMask=WORLD_GROUP,
                              physicsClientId=cid)
        return self._caster.readout(
            hits, self.scene.is_target_lut, noise, rng if rng is not None else self.rng
        )

    # -- lifetime ---------------------------------------------------------------------------

    def close(self) -> None:
        if not self._closed:
            p.disconnect(physicsClientId=self.client_id)
            self._closed = True

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        # At interpreter shutdown pybullet (and contextlib) may already be gone; never raise here.
        try:
            self.close()
        except Exception:  # noqa: BLE001
            pass
