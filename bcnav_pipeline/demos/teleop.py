"""Keyboard teleoperation: a person drives the robot and the drive is recorded (DESIGN §4).

Keys (pybullet key codes; held keys act every control period)::

    up / w      forward at the current speed       left / a    turn left (CCW)
    down / s    reverse (0 m/s for the Husky limits: brake)   right / d   turn right
    + / -       speed up / down by 10 % of the maximum      space       stop
    q / Esc / Enter   finish the recording

:func:`handle_keys` turns one poll of key events into a command; it is pure, so a scripted key
sequence (:class:`ScriptedKeys`) exercises exactly the code a person at the keyboard does.
:func:`teleop_session` runs the loop at the control rate and returns a :class:`Recording`
(source ``teleop``); the pybullet GUI that shows the world and reads the keyboard is in
:mod:`bcnav_pipeline.sim.teleop_gui`.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, replace
from typing import Any, Protocol

import numpy as np

from bcnav_pipeline.config import RobotParams
from bcnav_pipeline.demos.recording import Recording, recording_from_arrays
from bcnav_pipeline.demos.scripted import DriveSim, collided_of, pose_of

logger = logging.getLogger(__name__)

# pybullet keyboard codes (pybullet.B3G_* and ord()) and event flags.
KEY_UP, KEY_DOWN, KEY_LEFT, KEY_RIGHT = 65297, 65298, 65295, 65296
KEY_RETURN, KEY_ESCAPE, KEY_SPACE = 65309, 27, ord(" ")
KEY_IS_DOWN, KEY_WAS_TRIGGERED, KEY_WAS_RELEASED = 1, 2, 4

FORWARD = (KEY_UP, ord("w"))
BACKWARD = (KEY_DOWN, ord("s"))
LEFT = (KEY_LEFT, ord("a"))
RIGHT = (KEY_RIGHT, ord("d"))
FASTER = (ord("+"), ord("="))
SLOWER = (ord("-"),)
STOP = (KEY_SPACE,)
FINISH = (ord("q"), KEY_ESCAPE, KEY_RETURN)

#: Letters of a scripted key sequence -> key codes (``^ v < >`` are the arrows).
SCRIPT_KEYS = {"^": KEY_UP, "v": KEY_DOWN, "<": KEY_LEFT, ">": KEY_RIGHT, " ": KEY_SPACE,
               "\n": KEY_RETURN}


@dataclass(frozen=True)
class TeleopState:
    """Operator settings that persist between polls."""

    speed_fraction: float = 0.6  # of robot.max_speed_mps
    turn_fraction: float = 0.6  # of robot.max_yaw_rate_radps
    done: bool = False


def _held(events: Mapping[int, int], keys: Iterable[int]) -> bool:
    return any(events.get(k, 0) & (KEY_IS_DOWN | KEY_WAS_TRIGGERED) for k in keys)


def _pressed(events: Mapping[int, int], keys: Iterable[int]) -> bool:
    return any(events.get(k, 0) & KEY_WAS_TRIGGERED for k in keys)


def handle_keys(
    events: Mapping[int, int], state: TeleopState, robot: RobotParams
) -> tuple[float, float, TeleopState]:
    """``(v_mps, omega_radps, new_state)`` for one poll of pybullet key events.

    >>> v, w, s = handle_keys({ord("w"): KEY_IS_DOWN, KEY_LEFT: KEY_IS_DOWN}, TeleopState(),
    ...                       RobotParams())
    >>> round(v, 3), round(w, 3), s.done
    (0.6, 0.9, False)
    >>> handle_keys({ord("q"): KEY_WAS_TRIGGERED}, TeleopState(), RobotParams())[2].done
    True
    """
    if _pressed(events, FASTER):
        state = replace(state, speed_fraction=min(1.0, round(state.speed_fraction + 0.1, 6)))
    if _pressed(events, SLOWER):
        state = replace(state, speed_fraction=max(0.1, round(state.speed_fraction - 0.1, 6)))
    if _pressed(events, FINISH):
        state = replace(state, done=True)
    if _held(events, STOP):
        return 0.0, 0.0, state
    v = 0.0
    if _held(events, FORWARD):
        v += state.speed_fraction * robot.max_speed_mps
    if _held(events, BACKWARD):
        v -= state.speed_fraction * robot.max_reverse_speed_mps
    omega = 0.0
    if _held(events, LEFT):
        omega += state.turn_fraction * robot.max_yaw_rate_radps
    if _held(events, RIGHT):
        omega -= state.turn_fraction * robot.max_yaw_rate_radps
    return v, omega, state


class KeySource(Protocol):
    """Anything that yields one poll of key events (``{key_code: flags}``) per call."""

    def poll(self) -> Mapping[int, int]: ...


class ScriptedKeys:
    """A key sequence for headless runs: ``[(frames, "keys"), ...]``.

    Each step holds the keys named by the characters (``w a s d q + -``, ``^ v < >`` arrows,
    space, newline) for ``frames`` polls: the first poll of a key reports it as just pressed,
    later ones as held. After the script, polls report ``q`` pressed (finish).

    >>> keys = ScriptedKeys([(2, "w")])
    >>> [keys.poll(), keys.poll(), keys.poll()]
    [{119: 3}, {119: 1}, {113: 2}]
    """

    def __init__(self, script: Iterable[tuple[int, str]]) -> None:
        self._polls: list[dict[int, int]] = []
        for frames, chars in script:
            codes = [SCRIPT_KEYS.get(c, ord(c)) for c in chars]
            for i in range(int(frames)):
                flag = KEY_IS_DOWN | KEY_WAS_TRIGGERED if i == 0 else KEY_IS_DOWN
                self._polls.append({code: flag for code in codes})
        self._next = 0

    def poll(self) -> Mapping[int, int]:
        if self._next < len(self._polls):
            self._next += 1
            return self._polls[self._next - 1]
        return {ord("q"): KEY_WAS_TRIGGERED}


def teleop_session(
    sim: DriveSim,
    keys: KeySource,
    start: tuple[float, float, float],
    goal_xy_m: tuple[float, float],
    *,
    world: str,
    task_id: str,
    robot: RobotParams,
    control_rate_hz: float,
    goal_tolerance_m: float = 0.3,
    max_duration_s: float = 600.0,
    realtime: bool = False,
    on_step: Callable[[np.ndarray], Any] | None = None,
    origin: str = "teleop",
) -> Recording:
    """Drive ``sim`` from ``start`` with ``keys`` until finished, at the goal or out of time.

    Sample k is the pose at ``k / control_rate_hz`` and the command applied from it; the last
    sample is the final pose with a zero command. ``realtime`` paces the loop to the wall clock
    (a person at the keyboard); ``on_step(pose)`` lets a viewer follow the robot.
    """
    dt = 1.0 / control_rate_hz
    sim.set_pose(*start)
    pose = pose_of(sim.pose)
    state = TeleopState()
    ts, poses, vs, omegas = [], [], [], []
    collisions = 0
    next_tick = time.monotonic()
    ended = "time"
    for k in range(math.ceil(max_duration_s * control_rate_hz)):
        if math.dist(pose[:2], goal_xy_m) <= goal_tolerance_m:
            ended = "goal"
            break
        v, omega, state = handle_keys(keys.poll(), state, robot)
        if state.done:
            ended = "key"
            break
        ts.append(k * dt)
        poses.append(pose)
        vs.append(v)
        omegas.append(omega)
        result = sim.step(v, omega)
        pose = pose_of(result)
        collisions += int(collided_of(result))
        if on_step is not None:
            on_step(pose)
        if realtime:
            next_tick += dt
            time.sleep(max(0.0, next_tick - time.monotonic()))
    ts.append(len(ts) * dt)
    poses.append(pose)
    vs.append(0.0)
    omegas.append(0.0)
    logger.info("teleop %s/%s: %d samples, ended by %s, %d blocked steps", world, task_id,
                len(ts), ended, collisions)
    return recording_from_arrays(
        np.asarray(ts), np.asarray(poses), world=world, task_id=task_id, source="teleop",
        origin=origin, v_mps=np.asarray(vs), omega_radps=np.asarray(omegas),
        extra={"ended_by": ended, "blocked_steps": collisions},
    )
