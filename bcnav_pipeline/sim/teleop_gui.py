"""The pybullet GUI for keyboard teleop: shows the world, follows the robot, reads the keys.

Kept apart from :mod:`.teleop` (pure) so that headless runs never open a window. The GUI is a
second pybullet client that only draws: the world's obstacles (via the simulator's own scene
builder) and a robot-sized box moved to the simulated pose after every step.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from bcnav_pipeline.config import RobotParams
from bcnav_pipeline.worlds.model import World

logger = logging.getLogger(__name__)

HELP_TEXT = "w/up forward  a,d/left,right turn  space stop  +/- speed  q/Esc finish"


class PybulletViewer:
    """A pybullet GUI window: ``poll()`` returns its key events, ``show(pose)`` moves the robot."""

    def __init__(self, world: World, robot: RobotParams) -> None:
        import pybullet as p

        from bcnav_pipeline.sim.scene import build_scene

        self._p = p
        self.client = p.connect(p.GUI)
        if self.client < 0:
            raise RuntimeError("cannot open the pybullet GUI (no display? try xvfb-run)")
        p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0, physicsClientId=self.client)
        p.configureDebugVisualizer(p.COV_ENABLE_KEYBOARD_SHORTCUTS, 0,
                                   physicsClientId=self.client)
        build_scene(world, self.client)
        half = [robot.length_m / 2, robot.width_m / 2, robot.height_m / 2]
        shape = p.createVisualShape(p.GEOM_BOX, halfExtents=half, rgbaColor=[0.9, 0.8, 0.1, 1],
                                    physicsClientId=self.client)
        self._robot = p.createMultiBody(baseVisualShapeIndex=shape, physicsClientId=self.client)
        self._z = robot.height_m / 2
        p.addUserDebugText(HELP_TEXT, [0, -1.0, 0.1], textSize=1.2,
                           physicsClientId=self.client)

    def poll(self) -> Mapping[int, int]:
        return self._p.getKeyboardEvents(physicsClientId=self.client)

    def show(self, pose: np.ndarray) -> Any:
        p = self._p
        x, y, yaw = (float(v) for v in pose)
        p.resetBasePositionAndOrientation(self._robot, [x, y, self._z],
                                          p.getQuaternionFromEuler([0, 0, yaw]),
                                          physicsClientId=self.client)
        p.resetDebugVisualizerCamera(6.0, math.degrees(yaw) - 90, -50, [x, y, 0],
                                     physicsClientId=self.client)

    def close(self) -> None:
        try:
            self._p.disconnect(physicsClientId=self.client)
        except Exception as exc:  # noqa: BLE001 - the window may already be gone
            logger.debug("closing the pybullet GUI: %s", exc)
