"""One waypoint's drive with the DWA local planner, tick by tick (a decision's control loop).

:func:`drive_to_waypoint` runs the planner until the waypoint is reached (a pass-through
waypoint: passed within 0.5 m), the robot is blocked (no admissible motion for
:data:`BLOCKED_PATIENCE_TICKS` ticks, or no 5 cm of progress towards the waypoint for
``progress_timeout_s``), ``timeout_s`` elapses, a step collides, or the robot comes within the
stop radius of the stop point (the final goal), and returns every control step's pose and
command.

One tick's logic is one compiled function, :func:`control_tick` (the bookkeeping above and the
DWA scoring, :func:`~bcnav_pipeline.nav.dwa_kernel.score_tick`). Two loops call it:

* with the simulator's :class:`~bcnav_pipeline.sim.kinematic.KinematicModel` the whole loop is
  compiled (:func:`kinematic_drive_loop`), each step the simulator's own compiled
  :func:`~bcnav_pipeline.sim.kinematic.kinematic_step`: what the planner demonstrator and the
  evaluation run;
* with a ``step(v, omega) -> (pose, collided)`` callback, a Python loop around the same
  compiled tick. It exists for the ``dynamic`` motion model, whose pybullet physics cannot run
  inside numba (and serves toy simulators in tests).

The scoring target and its goal map are fixed before the first tick, from the start pose
(:meth:`DWAPlanner.scoring_target`, :meth:`DWAPlanner.goal_potential`). No I/O.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal, NamedTuple, Protocol

import numpy as np
from numba import njit

from bcnav_pipeline.nav import dwa_kernel
from bcnav_pipeline.nav.dwa_kernel import DWAScorer, GoalPotential
from bcnav_pipeline.nav.local_planner import DWAPlanner
from bcnav_pipeline.numba_cache import njit_cached
from bcnav_pipeline.sim import kinematic
from bcnav_pipeline.sim.kinematic import KinematicModel, kinematic_step
from bcnav_pipeline.worlds import geometry

Outcome = Literal["stopped", "reached", "blocked", "timed_out", "collided"]
StepFn = Callable[[float, float], tuple[np.ndarray, bool]]

#: outcome codes of :func:`control_tick` and :func:`kinematic_drive_loop`, indices of OUTCOMES
OUTCOMES: tuple[Outcome, ...] = ("stopped", "reached", "blocked", "timed_out", "collided")
STOPPED, REACHED, BLOCKED, TIMED_OUT, COLLIDED = range(5)
CONTINUE = -1

#: consecutive ticks without an admissible arc after which a drive is blocked
BLOCKED_PATIENCE_TICKS = 5
PROGRESS_M = 0.05  # progress towards the waypoint counts in steps of this [m]
PASS_RADIUS_M = 0.5  # a pass-through waypoint is passed when left after coming this close [m]


class Route(NamedTuple):
    """A drive's fixed inputs to :func:`control_tick`."""

    waypoint_x_m: float
    waypoint_y_m: float
    target_x_m: float  # what the arcs are scored against (DWAPlanner.scoring_target)
    target_y_m: float
    pass_through: bool
    stop_active: bool  # stop within stop_radius_m of the stop point
    stop_x_m: float
    stop_y_m: float
    stop_radius_m: float
    progress_patience_ticks: int  # blocked after this many ticks without progress
    blocked_patience_ticks: int


class DriveProgress(NamedTuple):
    """What :func:`control_tick` carries from one tick to the next."""

    best_m: float  # the nearest the robot came to the waypoint, in PROGRESS_M steps
    best_tick: int  # when
    closest_m: float  # the nearest it came at all
    blocked_ticks: int  # consecutive ticks without an admissible arc


@njit(cache=True, nogil=True)
def _pymin(a: float, b: float) -> float:
    # Python's min(a, b): the first argument unless the second is strictly smaller
    return b if b < a else a  # noqa: FURB136


@njit_cached(dwa_kernel)
def control_tick(x: float, y: float, yaw: float, v: float, w: float, tick: int,
                 progress: DriveProgress, route: Route, scorer: DWAScorer,
                 potential: GoalPotential) -> tuple[int, float, float, DriveProgress]:
    """Tick ``tick`` of a drive at pose ``(x, y, yaw)`` with executed velocity ``(v, w)``:
    ``(CONTINUE, v, omega, progress)`` with the command to send, or an outcome code with the
    velocity the drive ends with."""
    if route.stop_active and math.hypot(route.stop_x_m - x, route.stop_y_m - y) <= (
            route.stop_radius_m):
        return STOPPED, v, w, progress
    dist_m = math.hypot(route.waypoint_x_m - x, route.waypoint_y_m - y)
    closest_m = progress.closest_m
    if route.pass_through and closest_m <= PASS_RADIUS_M and dist_m > closest_m + 0.01:
        # passed: it came within PASS_RADIUS_M and now moves away again
        return REACHED, v, w, progress
    closest_m = _pymin(closest_m, dist_m)
    best_m, best_tick = progress.best_m, progress.best_tick
    if dist_m < best_m - PROGRESS_M:
        best_m, best_tick = dist_m, tick
    elif tick - best_tick >= route.progress_patience_ticks:
        return BLOCKED, v, w, progress
    if dist_m <= scorer.goal_tolerance_m:
        return REACHED, v, w, progress
    sample, cmd_v, cmd_w = dwa_kernel.score_tick(x, y, yaw, v, w, route.target_x_m,
                                                 route.target_y_m, scorer, potential)
    blocked_ticks = 0
    if sample < 0:  # a zero command this tick
        blocked_ticks = progress.blocked_ticks + 1
        if blocked_ticks >= route.blocked_patience_ticks:
            return BLOCKED, 0.0, 0.0, progress
    return CONTINUE, cmd_v, cmd_w, DriveProgress(best_m, best_tick, closest_m, blocked_ticks)


@njit_cached(dwa_kernel, kinematic, geometry)
def kinematic_drive_loop(x: float, y: float, yaw: float, v: float, w: float, route: Route,
                         scorer: DWAScorer, potential: GoalPotential, model: KinematicModel,
                         poses: np.ndarray, commands: np.ndarray) -> tuple[int, int, float, float]:
    """The drive with the kinematic motion model, compiled: up to ``len(poses)`` ticks, each
    step's pose written into ``poses`` and its command into ``commands``. Returns
    ``(outcome, steps, v, omega)``."""
    progress = DriveProgress(np.inf, 0, np.inf, 0)
    steps = 0
    for tick in range(poses.shape[0]):
        code, cmd_v, cmd_w, progress = control_tick(x, y, yaw, v, w, tick, progress, route,
                                                    scorer, potential)
        if code != CONTINUE:
            return code, steps, cmd_v, cmd_w
        x, y, yaw, collided = kinematic_step(x, y, yaw, cmd_v, cmd_w, model)
        poses[steps, 0], poses[steps, 1], poses[steps, 2] = x, y, yaw
        commands[steps, 0], commands[steps, 1] = cmd_v, cmd_w
        steps += 1
        v, w = cmd_v, cmd_w
        if collided:
            return COLLIDED, steps, v, w
    return TIMED_OUT, steps, v, w


@dataclass(frozen=True)
class DriveResult:
    """How a :func:`drive_to_waypoint` call ended, and the steps it took."""

    outcome: Outcome
    pose: np.ndarray  # (3,) where the drive ended
    velocity: tuple[float, float]  # the executed (v, omega) at the end
    poses: np.ndarray  # (ticks, 3) the pose after each control step
    commands: np.ndarray  # (ticks, 2) the (v, omega) sent at each step

    @property
    def ticks(self) -> int:
        return len(self.commands)


def drive_to_waypoint(
    planner: DWAPlanner,
    waypoint_xy_m: np.ndarray,
    pose: np.ndarray,
    velocity: tuple[float, float],
    motion: KinematicModel | StepFn,
    stop_xy_m: np.ndarray | None = None,
    stop_radius_m: float = 0.0,
    pass_through_m: float = 0.0,
) -> DriveResult:
    """Drive with ``planner`` from ``pose`` at executed ``velocity`` towards the waypoint
    (module docstring), stopping within ``stop_radius_m`` of ``stop_xy_m`` when given;
    ``pass_through_m`` > 0 makes the waypoint intermediate (:meth:`DWAPlanner.scoring_target`).

    ``motion``: the simulator's :class:`KinematicModel` (the compiled loop; the caller then
    takes over the end pose, e.g. ``Simulation.adopt_pose``), or ``step(v, omega) -> (pose,
    collided)``, which applies one control period (any motion model).
    """
    pose = np.asarray(pose, dtype=np.float64)
    waypoint = np.asarray(waypoint_xy_m, dtype=np.float64)[:2]
    x, y, yaw = float(pose[0]), float(pose[1]), float(pose[2])
    stop_active = stop_xy_m is not None
    sx, sy = (float(stop_xy_m[0]), float(stop_xy_m[1])) if stop_xy_m is not None else (0.0, 0.0)
    target, potential = waypoint, dwa_kernel.NO_GOAL_POTENTIAL
    # the first tick scores arcs unless the robot is at the stop point or the waypoint already
    first_scored = not (stop_active and math.hypot(sx - x, sy - y) <= stop_radius_m) and (
        math.hypot(waypoint[0] - x, waypoint[1] - y) > planner.params.goal_tolerance_m)
    if first_scored:
        target = planner.scoring_target(pose, waypoint, pass_through_m)
        potential = planner.goal_potential(pose, target)
    params, dt_s = planner.params, planner.control_dt_s
    route = Route(
        waypoint_x_m=float(waypoint[0]), waypoint_y_m=float(waypoint[1]),
        target_x_m=float(target[0]), target_y_m=float(target[1]),
        pass_through=pass_through_m > 0, stop_active=stop_active, stop_x_m=sx, stop_y_m=sy,
        stop_radius_m=float(stop_radius_m),
        progress_patience_ticks=math.ceil(params.progress_timeout_s / dt_s),
        blocked_patience_ticks=BLOCKED_PATIENCE_TICKS,
    )
    max_ticks = math.ceil(params.timeout_s / dt_s)
    v, w = float(velocity[0]), float(velocity[1])
    if isinstance(motion, KinematicModel):
        poses, commands = np.empty((max_ticks, 3)), np.empty((max_ticks, 2))
        code, steps, v, w = kinematic_drive_loop(x, y, yaw, v, w, route, planner.scorer,
                                                 potential, motion, poses, commands)
        poses, commands = poses[:steps], commands[:steps]
    else:
        code, v, w, poses, commands = _step_loop(motion, pose, v, w, route, planner.scorer,
                                                 potential, max_ticks)
    end = poses[-1].copy() if len(poses) else pose.copy()
    return DriveResult(OUTCOMES[code], end, (float(v), float(w)), poses, commands)


class Drivable(Protocol):
    """What :func:`drive_in` needs from a simulator (:class:`bcnav_pipeline.sim.Simulation`)."""

    def kinematic_model(self) -> KinematicModel | None: ...
    def step(self, v_mps: float, omega_radps: float) -> Any: ...  # .pose, .collided
    def adopt_pose(self, pose: np.ndarray) -> None: ...  # (kinematic model only)


def drive_in(
    sim: Drivable,
    planner: DWAPlanner,
    waypoint_xy_m: np.ndarray,
    pose: np.ndarray,
    velocity: tuple[float, float],
    stop_xy_m: np.ndarray | None = None,
    stop_radius_m: float = 0.0,
    pass_through_m: float = 0.0,
    compiled: bool = True,
) -> DriveResult:
    """:func:`drive_to_waypoint` in ``sim`` from its current ``pose``: compiled with its
    kinematic model (then ``sim`` takes over the end pose), else (the dynamic model, or
    ``compiled=False``) through ``sim.step``. The same trajectory either way."""
    model = sim.kinematic_model() if compiled else None
    if model is None:
        def step(v: float, w: float) -> tuple[np.ndarray, bool]:
            stepped = sim.step(v, w)
            return stepped.pose, bool(stepped.collided)

        return drive_to_waypoint(planner, waypoint_xy_m, pose, velocity, step, stop_xy_m,
                                 stop_radius_m, pass_through_m)
    result = drive_to_waypoint(planner, waypoint_xy_m, pose, velocity, model, stop_xy_m,
                               stop_radius_m, pass_through_m)
    if result.ticks:
        sim.adopt_pose(result.pose)
    return result


def _step_loop(step: StepFn, pose: np.ndarray, v: float, w: float, route: Route,
               scorer: DWAScorer, potential: GoalPotential, max_ticks: int
               ) -> tuple[int, float, float, np.ndarray, np.ndarray]:
    """:func:`kinematic_drive_loop` with ``step`` as the motion, in Python (module docstring)."""
    progress = DriveProgress(math.inf, 0, math.inf, 0)
    poses: list[np.ndarray] = []
    commands: list[tuple[float, float]] = []
    code = TIMED_OUT
    for tick in range(max_ticks):
        code, cmd_v, cmd_w, progress = control_tick(float(pose[0]), float(pose[1]),
                                                    float(pose[2]), v, w, tick, progress,
                                                    route, scorer, potential)
        if code != CONTINUE:
            v, w = cmd_v, cmd_w
            break
        stepped, collided = step(cmd_v, cmd_w)
        pose = np.array(stepped, dtype=np.float64).reshape(3)
        poses.append(pose)
        commands.append((cmd_v, cmd_w))
        v, w = cmd_v, cmd_w
        if collided:
            code = COLLIDED
            break
    else:
        code = TIMED_OUT
    return (code, v, w, np.asarray(poses, dtype=np.float64).reshape(-1, 3),
            np.asarray(commands, dtype=np.float64).reshape(-1, 2))
