"""The planner demonstrator: D_nav from the classical stack (paper §3.4.1, Fig. 2B-C).

At each *decision* the demonstrator

1. records the state (pose, lidar, semantic, goal bearing/distance) — the first control frame
   of the decision, marked in ``decision_frames``;
2. asks the global planner for a plan and takes the first plan point at least
   ``nav.lookahead_m`` (2.0 m) from the robot (the goal itself when it is nearer);
3. picks the waypoint class nearest, by direction, to that sub-goal. The class waypoint may lie
   in inflated space (it is 2 m away on a fixed arc, not on the plan): then the nearest class,
   by angle, whose waypoint the footprint can occupy is used instead (counted in
   ``substitutions``); a class whose waypoint just blocked the robot is skipped once;
4. lets the DWA local planner drive to that waypoint at the control rate, recording every
   control frame (state, commanded ``(v, omega)``, active class); with
   ``nav.waypoint_pass_through_m`` > 0 (default) the robot drives *through* the waypoint
   without braking for it (it counts as reached when passed within 0.5 m), so decisions
   follow each other at speed instead of stop-and-go,

until the goal is within ``nav.goal_tolerance_m`` (success), a collision,
``nav.max_decisions`` decisions, or :data:`MAX_BLOCKED_IN_PLACE` blocked decisions in a row
without moving (failures). The simulator is anything with the
:class:`SimLike` methods; this module does not import pybullet.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Literal, Protocol

import numpy as np

from bcnav_pipeline.actions import (
    class_to_world_waypoint,
    nearest_class_world,
    waypoint_angles_rad,
)
from bcnav_pipeline.config import ActionParams, NavParams, Params
from bcnav_pipeline.constants import (
    ACTION,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_SEMANTIC,
    OBS_STATE,
    WAYPOINT_CLASS,
)
from bcnav_pipeline.features import goal_features
from bcnav_pipeline.nav.drive import Drivable, DriveResult, drive_in
from bcnav_pipeline.nav.global_planner import NoPathError, lookahead_point
from bcnav_pipeline.nav.stack import NavStack
from bcnav_pipeline.parallel.world_cache import world_runtime

if TYPE_CHECKING:
    from bcnav_pipeline.data.episode import Episode

logger = logging.getLogger(__name__)

Outcome = Literal["success", "collision", "decision_budget", "no_path", "stuck"]

#: Consecutive blocked decisions without moving (> 0.1 m) after which an episode gives up.
MAX_BLOCKED_IN_PLACE = 12


class SimLike(Drivable, Protocol):
    """What the demonstrator needs from :class:`bcnav_pipeline.sim.Simulation`: a
    :class:`~bcnav_pipeline.nav.drive.Drivable` it can place and scan."""

    def set_pose(self, x_m: float, y_m: float, yaw_rad: float) -> Any: ...
    @property
    def pose(self) -> np.ndarray: ...  # (3,) x, y, yaw
    def scan(self, rng: np.random.Generator | None = None,
             pose: np.ndarray | None = None) -> Any: ...  # .lidar_m, .semantic


@dataclass
class DemoResult:
    """One demonstration: per-frame arrays (DESIGN §2 raw keys) and what happened."""

    frames: dict[str, np.ndarray]
    decision_frames: list[int]
    decision_classes: list[int]
    outcome: Outcome
    substitutions: int = 0
    waypoint_outcomes: dict[str, int] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        return self.outcome == "success"

    @property
    def num_frames(self) -> int:
        return len(self.frames[ACTION])

    def path_length_m(self) -> float:
        xy = self.frames[OBS_STATE][:, :2]
        return float(np.hypot(*np.diff(xy, axis=0).T).sum()) if len(xy) > 1 else 0.0


def _pose_array(pose: Any) -> np.ndarray:
    return np.asarray(pose, dtype=np.float64).reshape(3)


def choose_class(
    stack: NavStack,
    pose: np.ndarray,
    subgoal_xy_m: np.ndarray,
    actions: ActionParams,
    skip: frozenset[int] = frozenset(),
) -> tuple[int, int]:
    """``(class, nearest)``: the class to execute and the class nearest to the sub-goal.

    They differ when the nearest class's waypoint is not free for the footprint
    (:func:`waypoint_is_free`), or is in ``skip``: then the nearest free class by angle is
    used; with no free class at all, the nearest one is kept.
    """
    nearest = nearest_class_world(subgoal_xy_m, pose, actions)
    angles = waypoint_angles_rad(actions)
    order = np.argsort(np.abs(angles - angles[nearest]), kind="stable")
    for cls in (int(c) for c in order):
        if cls in skip:
            continue
        if waypoint_is_free(stack, class_to_world_waypoint(cls, pose, actions)):
            return cls, nearest
    return nearest, nearest


_HEADINGS_RAD = np.linspace(-math.pi, math.pi, 16, endpoint=False)


def waypoint_is_free(stack: NavStack, waypoint_xy_m: np.ndarray) -> bool:
    """True when the footprint fits at ``waypoint_xy_m`` with at least one of 16 headings
    (the robot may arrive there at any heading; e.g. one 0.6 m from a wall fits parallel to
    it but not facing it)."""
    poses = np.column_stack([np.full(len(_HEADINGS_RAD), waypoint_xy_m[0]),
                             np.full(len(_HEADINGS_RAD), waypoint_xy_m[1]), _HEADINGS_RAD])
    planner = stack.local_planner
    return bool((planner.footprint_clearance_m(poses) >= planner.required_clearance_m).any())


class _Recorder:
    """The demonstration's control frames (DESIGN §2 raw keys), row by row."""

    KEYS = (OBS_STATE, OBS_LIDAR, OBS_SEMANTIC, OBS_GOAL, ACTION, WAYPOINT_CLASS)

    def __init__(self) -> None:
        self.rows: dict[str, list[np.ndarray]] = {key: [] for key in self.KEYS}

    def add_drive(self, sim: SimLike, start: np.ndarray, drive: DriveResult, goal_xy: np.ndarray,
                  cls: int, rng: np.random.Generator | None) -> None:
        """A frame per control step of ``drive``: the pose before the step, scanned there
        (a scan depends on the pose alone, and the scans draw sensor noise in frame order, as
        if taken while driving), the goal features there, the command sent and the class."""
        before = np.concatenate([start[None], drive.poses[:-1]])
        for pose, command in zip(before, drive.commands):
            scan = sim.scan(pose=pose) if rng is None else sim.scan(rng=rng, pose=pose)
            values = (pose, scan.lidar_m, scan.semantic, goal_features(pose, goal_xy), command)
            for key, value in zip(self.KEYS, values):
                self.rows[key].append(np.asarray(value, dtype=np.float32))
            self.rows[WAYPOINT_CLASS].append(np.array([cls], dtype=np.int64))

    def __len__(self) -> int:
        return len(self.rows[ACTION])

    def arrays(self, num_beams: int) -> dict[str, np.ndarray]:
        widths = dict(zip(self.KEYS, (3, num_beams, num_beams, 2, 2, 1)))
        return {key: np.stack(rows) if rows else np.zeros(
                    (0, widths[key]), dtype=np.int64 if key == WAYPOINT_CLASS else np.float32)
                for key, rows in self.rows.items()}


def run_planner_demo(
    sim: SimLike,
    stack: NavStack,
    start: tuple[float, float, float],
    goal_xy: tuple[float, float],
    nav: NavParams,
    actions: ActionParams,
    num_beams: int = 72,
    rng: np.random.Generator | None = None,
) -> DemoResult:
    """Drive ``sim`` from ``start`` to ``goal_xy`` with the planner demonstrator (module doc).

    ``rng`` is handed to ``sim.scan`` (sensor noise), so an episode depends only on its own
    seed, not on what the simulator ran before."""
    goal = np.asarray(goal_xy, dtype=np.float64)
    stack.local_planner.reset()
    sim.set_pose(*start)
    pose = _pose_array(sim.pose)
    velocity = (0.0, 0.0)
    rec = _Recorder()
    decision_frames: list[int] = []
    decision_classes: list[int] = []
    substitutions = 0
    waypoint_outcomes: dict[str, int] = {}
    skip: frozenset[int] = frozenset()
    last_blocked_pose: np.ndarray | None = None
    blocked_in_place = 0

    def at_goal(p: np.ndarray) -> bool:
        return math.hypot(goal[0] - p[0], goal[1] - p[1]) <= nav.goal_tolerance_m

    outcome: Outcome = "decision_budget"
    for _ in range(nav.max_decisions):
        if at_goal(pose):
            outcome = "success"
            break
        try:
            path = stack.global_planner.plan(pose[:2], goal)
        except NoPathError as exc:
            logger.debug("%s", exc)
            outcome = "no_path"
            break
        subgoal = lookahead_point(path, pose[:2], nav.lookahead_m)
        if last_blocked_pose is None or np.hypot(*(pose[:2] - last_blocked_pose[:2])) > 0.1:
            skip = frozenset()
        cls, nearest = choose_class(stack, pose, subgoal, actions, skip)
        substitutions += int(cls != nearest)
        waypoint = class_to_world_waypoint(cls, pose, actions)
        decision_frames.append(len(rec))
        decision_classes.append(cls)
        result = drive_in(sim, stack.local_planner, waypoint, pose, velocity, stop_xy_m=goal,
                          stop_radius_m=nav.goal_tolerance_m,
                          pass_through_m=nav.waypoint_pass_through_m)
        rec.add_drive(sim, pose, result, goal, cls, rng)
        waypoint_outcomes[result.outcome] = waypoint_outcomes.get(result.outcome, 0) + 1
        pose, velocity = result.pose, result.velocity
        if not result.ticks:  # the decision produced no frame: not a decision
            decision_frames.pop()
            decision_classes.pop()
        if result.outcome == "collided":
            outcome = "collision"
            break
        if result.outcome == "blocked":
            moved_m = (math.inf if last_blocked_pose is None
                       else float(np.hypot(*(pose[:2] - last_blocked_pose[:2]))))
            if moved_m <= 0.1:
                blocked_in_place += 1
            else:
                blocked_in_place, last_blocked_pose = 1, pose.copy()
            if blocked_in_place >= MAX_BLOCKED_IN_PLACE:
                outcome = "stuck"
                break
            skip = skip | {cls}
    else:
        if at_goal(pose):
            outcome = "success"
    return DemoResult(
        frames=rec.arrays(num_beams),
        decision_frames=decision_frames,
        decision_classes=decision_classes,
        outcome=outcome,
        substitutions=substitutions,
        waypoint_outcomes=waypoint_outcomes,
    )


# ---------------------------------------------------------------------------------------------
# Seeded demonstrations as jobs (the stage fans them out with bcnav_pipeline.parallel)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DemoJob:
    """One seeded demonstration: everything a worker process needs (picklable)."""

    world: str
    episode_index: int
    seed: int
    params: Params


@dataclass
class DemoOutcome:
    """What a worker sends back: the demonstration, or why there is none."""

    job_index: int
    seed: int
    world: str
    start: tuple[float, float, float] | None
    goal: tuple[float, float] | None
    result: DemoResult | None
    failure: str | None  # None on success, else an outcome or "sampling"
    seconds: float

    @property
    def success(self) -> bool:
        return self.failure is None


def run_demo_job(job: DemoJob) -> DemoOutcome:
    """Sample a start/goal pair from ``job.seed`` and run the planner demonstrator there.

    Everything random comes from ``numpy.random.default_rng(job.seed)``, so the outcome is the
    same in any process and whatever that process ran before."""
    import time

    from bcnav_pipeline.nav.sampling import SamplingError, sample_start_goal

    t0 = time.perf_counter()
    p = job.params
    sim, stack = world_runtime(job.world, p.sim, p.nav)
    rng = np.random.default_rng(job.seed)
    try:
        pair = sample_start_goal(stack, rng, p.generate.min_start_goal_distance_m)
    except SamplingError as exc:
        logger.warning("episode %d: %s", job.episode_index, exc)
        return DemoOutcome(job.episode_index, job.seed, job.world, None, None, None, "sampling",
                           time.perf_counter() - t0)
    result = run_planner_demo(sim, stack, pair.start, pair.goal, p.nav, p.actions,
                              num_beams=p.sim.lidar.num_beams, rng=rng)
    failure = None if result.success else result.outcome
    if result.success and result.num_frames == 0:
        failure = "empty"
    return DemoOutcome(job.episode_index, job.seed, job.world, pair.start, pair.goal, result,
                       failure, time.perf_counter() - t0)


def outcome_to_episode(outcome: DemoOutcome) -> Episode:
    """A successful outcome as a raw :class:`~bcnav_pipeline.data.episode.Episode` with the
    metadata every stage keeps (source ``planner``) and, in ``extra``, the decision frames
    (``decision_frames``, read by the segment stage), the generation index and a few facts."""
    from bcnav_pipeline.data.episode import Episode, EpisodeMetadata
    from bcnav_pipeline.transforms.episodes import DECISION_FRAMES_KEY

    if not outcome.success or outcome.result is None:
        raise ValueError(f"episode {outcome.job_index} failed ({outcome.failure}); drop it")
    assert outcome.start is not None and outcome.goal is not None
    result = outcome.result
    meta = EpisodeMetadata(
        world=outcome.world,
        task_id=None,
        start=outcome.start,
        goal=outcome.goal,
        seed=outcome.seed,
        source="planner",
        extra={
            DECISION_FRAMES_KEY: [int(i) for i in result.decision_frames],
            "generation_index": outcome.job_index,
            "num_decisions": len(result.decision_frames),
            "class_substitutions": result.substitutions,
            "path_length_m": round(result.path_length_m(), 4),
        },
    )
    return Episode(frames=result.frames, metadata=meta)
