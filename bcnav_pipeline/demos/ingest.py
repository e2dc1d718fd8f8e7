"""From a validated recording to a control-rate raw episode (DESIGN §2 raw keys).

The recording is resampled to the control rate (:mod:`.resample`); at every frame the robot is
placed at the recorded pose in the simulated world and the lidar and semantic vectors are
re-simulated (a recorded LaserScan, when the bag has one, replaces the simulated lidar); the goal
bearing and distance come from the task's goal. ``action`` is the (v, omega) of the recording,
``waypoint_class`` is :data:`NO_CLASS` (-1): a human does not drive by waypoint classes; the
classes come from the 2 m segmentation in the ``segment`` stage.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np

from bcnav_pipeline.constants import (
    ACTION,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_SEMANTIC,
    OBS_STATE,
    WAYPOINT_CLASS,
)
from bcnav_pipeline.data.episode import Episode, EpisodeMetadata
from bcnav_pipeline.demos.recording import Recording
from bcnav_pipeline.demos.resample import ControlRateTrack, resample_to_rate
from bcnav_pipeline.features import goal_features
from bcnav_pipeline.worlds.model import World

NO_CLASS = -1


class ScanSim(Protocol):
    """What re-simulation needs from :class:`bcnav_pipeline.sim.Simulation`."""

    def set_pose(self, x_m: float, y_m: float, yaw_rad: float) -> Any: ...
    def scan(self) -> Any: ...


def resimulate_features(
    sim: ScanSim, track: ControlRateTrack, goal_xy_m: tuple[float, float]
) -> dict[str, np.ndarray]:
    """Lidar (T, B), semantic (T, B) and goal (T, 2) at every pose of ``track`` (float32)."""
    lidar, semantic, goal = [], [], []
    for k, pose in enumerate(track.poses_xyyaw):
        sim.set_pose(float(pose[0]), float(pose[1]), float(pose[2]))
        scan = sim.scan()
        lidar.append(track.lidar_m[k] if track.lidar_m is not None else scan.lidar_m)
        semantic.append(scan.semantic)
        goal.append(goal_features(pose, np.asarray(goal_xy_m)))
    return {
        OBS_LIDAR: np.asarray(lidar, dtype=np.float32),
        OBS_SEMANTIC: np.asarray(semantic, dtype=np.float32),
        OBS_GOAL: np.asarray(goal, dtype=np.float32),
    }


def recording_to_episode(
    rec: Recording, world: World, sim: ScanSim, control_rate_hz: float
) -> Episode:
    """The raw episode of a validated recording (module docstring)."""
    task = world.tasks[rec.task_id]
    track = resample_to_rate(rec, control_rate_hz)
    features = resimulate_features(sim, track, task.goal_xy_m)
    frames = {
        OBS_STATE: track.poses_xyyaw.astype(np.float32),
        **features,
        ACTION: np.stack([track.v_mps, track.omega_radps], axis=1).astype(np.float32),
        WAYPOINT_CLASS: np.full((len(track.t_s), 1), NO_CLASS, dtype=np.int64),
    }
    start = tuple(float(v) for v in track.poses_xyyaw[0])
    metadata = EpisodeMetadata(
        world=world.name,
        task_id=rec.task_id,
        start=start,  # type: ignore[arg-type]
        goal=(float(task.goal_xy_m[0]), float(task.goal_xy_m[1])),
        seed=rec.seed,
        source=rec.source,
        extra={
            "recording": rec.origin,
            "task_kind": task.kind,
            "recorded_samples": len(rec),
            "recorded_duration_s": round(rec.duration_s, 6),
            "lidar": "recorded" if rec.lidar_m is not None else "simulated",
            **rec.extra,
        },
    )
    return Episode(frames=frames, metadata=metadata)
