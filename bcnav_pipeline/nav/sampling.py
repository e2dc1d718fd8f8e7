"""Random start/goal pairs for demonstrations and sanity checks."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from bcnav_pipeline.nav.stack import NavStack


class SamplingError(RuntimeError):
    """No valid start/goal pair was found within the attempt budget."""


@dataclass(frozen=True)
class StartGoal:
    start: tuple[float, float, float]  # x [m], y [m], yaw [rad]
    goal: tuple[float, float]  # x [m], y [m]


def sample_start_goal(
    stack: NavStack,
    rng: np.random.Generator,
    min_distance_m: float,
    clearance_m: float | None = None,
    max_attempts: int = 1000,
) -> StartGoal:
    """A start pose and a goal drawn uniformly from the world's spawn regions (a region picked
    with probability proportional to its area), at least ``min_distance_m`` apart, both with
    ``clearance_m`` to every obstacle (default: the footprint's circumscribed radius plus the
    local planner's padding, so any heading is collision-free), with room for the local
    planner's footprint check to turn the robot in place at the start, and joined by a global
    plan.

    Deterministic for a given ``rng`` state. Raises SamplingError after ``max_attempts``.
    """
    regions = stack.world.spawn_regions
    if not regions:
        raise SamplingError(f"world {stack.world.name!r} has no spawn regions")
    lo = np.array([r.min_xy_m for r in regions], dtype=np.float64)
    hi = np.array([r.max_xy_m for r in regions], dtype=np.float64)
    area = np.prod(hi - lo, axis=1)
    weights = area / area.sum()
    if clearance_m is None:
        fp = stack.local_planner.footprint
        clearance_m = fp.circumscribed_radius_m + stack.local_planner.params.footprint_padding_m

    def draw() -> np.ndarray:
        k = int(rng.choice(len(regions), p=weights))
        return lo[k] + rng.random(2) * (hi[k] - lo[k])

    for _ in range(max_attempts):
        start, goal = draw(), draw()
        yaw = float(rng.uniform(-math.pi, math.pi))
        if math.dist(start, goal) < min_distance_m:
            continue
        if min(stack.costmap.clearance_at(np.stack([start, goal]))) < clearance_m:
            continue
        if not _can_turn_in_place(stack, start):
            continue
        stack.global_planner.set_goal(goal)
        if not math.isfinite(stack.global_planner.cost_to_go(start)):
            continue
        return StartGoal(
            start=(float(start[0]), float(start[1]), yaw), goal=(float(goal[0]), float(goal[1]))
        )
    raise SamplingError(
        f"no start/goal pair at least {min_distance_m} m apart with {clearance_m:.2f} m "
        f"clearance in world {stack.world.name!r} after {max_attempts} attempts"
    )


def _can_turn_in_place(stack: NavStack, xy: np.ndarray, num_headings: int = 36) -> bool:
    yaws = np.linspace(-math.pi, math.pi, num_headings, endpoint=False)
    poses = np.column_stack([np.full(num_headings, xy[0]), np.full(num_headings, xy[1]), yaws])
    planner = stack.local_planner
    return bool((planner.footprint_clearance_m(poses) >= planner.required_clearance_m).all())
