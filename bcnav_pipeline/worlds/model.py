"""The world data model. Pure data: no pybullet, no numpy-heavy code.

Frames: the world frame has x east, y north, origin at the lower-left corner of the world's
bounding rectangle; yaw in radians, CCW positive from +x.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


class WorldFileError(ValueError):
    """A world file is missing, malformed or inconsistent; the message names file and field."""


class _Strict(BaseModel):
    # NaN and inf are rejected in every number of a world file.
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Obstacle(_Strict):
    """A static obstacle (walls are obstacles too, with label ``wall``)."""

    name: str = Field(description="Unique name within the world.")
    label: str = Field(description="Semantic label, e.g. 'wall', 'blue_box', 'crate_orange'.")
    shape: Literal["box", "cylinder"] = "box"
    center_xy_m: tuple[float, float] = Field(description="Centre in the world frame [m].")
    size_xy_m: tuple[float, float] | None = Field(
        default=None, description="Box extent along its own x and y axes [m] (box only)."
    )
    radius_m: float | None = Field(default=None, gt=0, description="Radius [m] (cylinder only).")
    height_m: float = Field(default=1.0, gt=0, description="Height above the floor [m].")
    yaw_rad: float = Field(default=0.0, description="Rotation about z [rad], CCW positive.")

    @model_validator(mode="after")
    def _shape_fields(self) -> "Obstacle":
        if self.shape == "box":
            if self.size_xy_m is None:
                raise ValueError(f"obstacle {self.name!r}: a box needs size_xy_m")
            if min(self.size_xy_m) <= 0:
                raise ValueError(f"obstacle {self.name!r}: size_xy_m must be positive")
        if self.shape == "cylinder" and self.radius_m is None:
            raise ValueError(f"obstacle {self.name!r}: a cylinder needs radius_m")
        return self

    def half_extents_xy_m(self) -> tuple[float, float]:
        if self.shape == "box":
            assert self.size_xy_m is not None
            return self.size_xy_m[0] / 2.0, self.size_xy_m[1] / 2.0
        assert self.radius_m is not None
        return self.radius_m, self.radius_m


class Task(_Strict):
    """A named navigation task: a start pose and a goal position."""

    kind: Literal["human", "eval"] = Field(
        description="'human': demonstrated for fine-tuning; 'eval': held out for evaluation."
    )
    start_xy_m: tuple[float, float]
    start_yaw_rad: float = 0.0
    goal_xy_m: tuple[float, float]

    def start_goal_distance_m(self) -> float:
        return math.dist(self.start_xy_m, self.goal_xy_m)


class SpawnRegion(_Strict):
    """An axis-aligned free-space rectangle for random starts and goals."""

    min_xy_m: tuple[float, float]
    max_xy_m: tuple[float, float]

    @model_validator(mode="after")
    def _ordered(self) -> "SpawnRegion":
        if self.max_xy_m[0] <= self.min_xy_m[0] or self.max_xy_m[1] <= self.min_xy_m[1]:
            raise ValueError("spawn region max_xy_m must exceed min_xy_m on both axes")
        return self


class World(_Strict):
    """A complete world: bounds, obstacles, avoidance targets, tasks and spawn regions."""

    name: str
    description: str = ""
    size_xy_m: tuple[float, float] = Field(description="Width (x) and depth (y) of the world [m].")
    obstacles: tuple[Obstacle, ...]
    target_labels: tuple[str, ...] = Field(
        description="Labels the human avoids with a wide berth (the paper's 'blue' label)."
    )
    tasks: dict[str, Task]
    spawn_regions: tuple[SpawnRegion, ...]

    @model_validator(mode="after")
    def _consistent(self) -> "World":
        if min(self.size_xy_m) <= 0:
            raise ValueError(f"size_xy_m {self.size_xy_m} must be positive on both axes")
        first_index: dict[str, int] = {}
        for index, obstacle in enumerate(self.obstacles):
            if obstacle.name in first_index:
                raise ValueError(
                    f"obstacle {obstacle.name!r}: duplicate name (obstacles.{first_index[obstacle.name]}"
                    f" and obstacles.{index})"
                )
            first_index[obstacle.name] = index
        labels = {o.label for o in self.obstacles}
        missing = [t for t in self.target_labels if t not in labels]
        if missing:
            raise ValueError(f"target_labels {missing} label no obstacle in the world")
        width, depth = self.size_xy_m
        for task_id, task in self.tasks.items():
            for what, (x, y) in (("start_xy_m", task.start_xy_m), ("goal_xy_m", task.goal_xy_m)):
                if not (0.0 <= x <= width and 0.0 <= y <= depth):
                    raise ValueError(
                        f"task {task_id!r}: {what} {x, y} lies outside the world "
                        f"(0..{width:g} x 0..{depth:g} m)"
                    )
        return self

    def target_obstacles(self) -> tuple[Obstacle, ...]:
        return tuple(o for o in self.obstacles if o.label in self.target_labels)

    def tasks_of_kind(self, kind: str) -> dict[str, Task]:
        return {k: t for k, t in self.tasks.items() if t.kind == kind}
