"""Ray layouts of the 72-beam lidar and the four-camera semantic sensor, and their readout.

Both sensors are cast together in one ``rayTestBatch`` per scan (pybullet's per-call overhead
dominates). Beam / segment i points at ``i * 360/n`` deg CCW from the heading.

Semantic sensor: four cameras sit at the chassis corners (front-left, rear-left, rear-right,
front-right) looking outwards along the diagonals (+45, +135, -135, -45 deg), each with
``camera_hfov_deg`` (120 deg) of horizontal field of view, so neighbouring cameras overlap by
30 deg. The 360 deg panorama is segmented by viewing angle: a camera ray leaving at angle phi
(robot frame, measured at the camera) belongs to segment ``round(phi / 5 deg)``. Every camera
casts ``rays_per_segment`` rays, spread over the segment's 5 deg, for every segment whose centre
lies inside its field of view; each ray reports the first body it hits, so occlusion is
respected. Segment i is 1.0 when any of its rays, from any camera, first hits a body whose
label is in the world's ``target_labels`` and lies within ``max_range_m`` of that camera.
Casting each camera's whole field of view (not only its 90 deg quadrant) leaves no blind strip
beside the chassis between two cameras.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from itertools import islice
from operator import itemgetter

import numpy as np

from bcnav_pipeline.config import LidarParams, RobotParams, SemanticParams

CAMERA_AXES_RAD = (math.pi / 4, 3 * math.pi / 4, -3 * math.pi / 4, -math.pi / 4)


@dataclass(frozen=True)
class Scan:
    """One full scan at a pose."""

    lidar_m: np.ndarray  # (72,) float32 ranges [m]; misses read the max range
    semantic: np.ndarray | None  # (72,) float32, 1.0 where a target-labelled object is
    # visible; None for a lidar-only scan (Simulation.scan(semantic=False))


@dataclass(frozen=True)
class RayLayout:
    """All rays of one scan in the robot frame (x forward, y left, z up)."""

    origins: np.ndarray  # (N, 3)
    directions: np.ndarray  # (N, 3) unit vectors
    lengths_m: np.ndarray  # (N,)
    num_beams: int  # the first num_beams rays are the lidar
    num_segments: int
    semantic_segment: np.ndarray  # (N - num_beams,) segment index of each semantic ray

    @property
    def num_rays(self) -> int:
        return len(self.origins)


def camera_positions_xy(robot: RobotParams) -> np.ndarray:
    """Robot-frame (x, y) of the four corner cameras, in CAMERA_AXES_RAD order."""
    a, b = robot.length_m / 2.0, robot.width_m / 2.0
    return np.array([[a, b], [-a, b], [-a, -b], [a, -b]])


def build_ray_layout(lidar: LidarParams, semantic: SemanticParams, robot: RobotParams) -> RayLayout:
    n = lidar.num_beams
    beam_angles = np.arange(n) * (2 * math.pi / n)
    lidar_dirs = np.stack([np.cos(beam_angles), np.sin(beam_angles), np.zeros(n)], axis=1)
    lidar_origins = np.tile([0.0, 0.0, lidar.mount_height_m], (n, 1))

    m, k = semantic.num_segments, semantic.rays_per_segment
    width = 2 * math.pi / m
    offsets = ((np.arange(k) + 0.5) / k - 0.5) * width
    centres = np.arange(m) * width
    half_fov = math.radians(semantic.camera_hfov_deg) / 2 + 1e-9
    cams_xy = camera_positions_xy(robot)
    origins_xy, angles, segments = [], [], []
    for cam_xy, axis in zip(cams_xy, CAMERA_AXES_RAD):
        off_axis = np.abs(np.arctan2(np.sin(centres - axis), np.cos(centres - axis)))
        for seg in np.flatnonzero(off_axis <= half_fov):
            for offset in offsets:
                origins_xy.append(cam_xy)
                angles.append(centres[seg] + offset)
                segments.append(seg)
    a = np.array(angles)
    sem_origins = np.column_stack(
        [np.array(origins_xy).reshape(-1, 2), np.full(len(a), semantic.camera_mount_height_m)]
    )
    sem_dirs = np.stack([np.cos(a), np.sin(a), np.zeros(len(a))], axis=1)
    segment = np.array(segments, dtype=np.int64)

    return RayLayout(
        origins=np.concatenate([lidar_origins, sem_origins]),
        directions=np.concatenate([lidar_dirs, sem_dirs]),
        lengths_m=np.concatenate([np.full(n, lidar.max_range_m), np.full(len(a), semantic.max_range_m)]),
        num_beams=n,
        num_segments=m,
        semantic_segment=segment,
    )


class RayCaster:
    """Turns a pose into world-frame ray endpoints and raw hits into a :class:`Scan`.

    Building the Python sequences ``rayTestBatch`` reads is most of a scan's Python cost (each
    new Python object costs tens of ns), so :meth:`endpoints` makes as few as it can: rays that
    start at the same robot-frame point (all lidar beams, each camera's rays) share one start
    list, and each end point is one tuple of two new floats and a shared z. The arithmetic is
    exactly that of rotating the robot-frame points with one ``(N, 2) @ (2, 2)`` product and
    shifting them, so the rays (and hence the hits) do not depend on how they are packaged.
    """

    def __init__(self, layout: RayLayout, lidar_max_range_m: float) -> None:
        self.layout = layout
        self.lidar_max_range_m = lidar_max_range_m
        origins = layout.origins
        unique, origin_index = np.unique(origins, axis=0, return_inverse=True)
        self._start_runs = _runs(origin_index.ravel().tolist())
        self._unique_origins_xy = unique[:, :2]
        self._unique_origins_z = unique[:, 2].tolist()
        self._ends_xy = np.ascontiguousarray(
            origins[:, :2] + layout.directions[:, :2] * layout.lengths_m[:, None]
        )
        self._ends_z = origins[:, 2].tolist()

    def endpoints(self, x_m: float, y_m: float, yaw_rad: float, lidar_only: bool = False
                  ) -> tuple[list, list]:
        """Ray start and end points in the world frame, as ``rayTestBatch`` reads them: a list
        of ``[x, y, z]`` starts (shared per origin) and a list of ``(x, y, z)`` ends;
        ``lidar_only``: the first ``num_beams`` rays only (the same points)."""
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        rot_t = np.array([[c, s], [-s, c]])
        shift = np.array([x_m, y_m])
        unique_xy = (self._unique_origins_xy @ rot_t + shift).tolist()
        unique = [[ux, uy, uz] for (ux, uy), uz in zip(unique_xy, self._unique_origins_z)]
        starts: list = []
        for index, count in self._start_runs:
            starts += [unique[index]] * count
        ends_xy = self._ends_xy @ rot_t  # all rays, then sliced: the same products either way
        ends_xy += shift
        if lidar_only:
            nb = self.layout.num_beams
            xy = iter(ends_xy[:nb].ravel().tolist())
            return starts[:nb], list(zip(xy, xy, self._ends_z[:nb]))
        xy = iter(ends_xy.ravel().tolist())
        return starts, list(zip(xy, xy, self._ends_z))

    def readout(
        self,
        hits: tuple,
        is_target_lut: np.ndarray,
        noise_std_m: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> Scan:
        """Convert ``rayTestBatch`` results into a :class:`Scan` (noise only on lidar hits).
        ``hits`` of the lidar rays only (``endpoints(..., lidar_only=True)``) give a scan with
        ``semantic=None``."""
        nb = self.layout.num_beams
        lidar_only = len(hits) == nb
        uids = np.fromiter(map(_HIT_UID, hits), dtype=np.int64,
                           count=nb if lidar_only else self.layout.num_rays)
        fractions = np.fromiter(map(_HIT_FRACTION, islice(hits, nb)), dtype=np.float64, count=nb)
        lidar = fractions * self.lidar_max_range_m
        if noise_std_m > 0.0:
            assert rng is not None
            hit = uids[:nb] >= 0
            lidar[hit] += rng.normal(0.0, noise_std_m, np.count_nonzero(hit))
            np.clip(lidar, 0.0, self.lidar_max_range_m, out=lidar)
        if lidar_only:
            return Scan(lidar_m=lidar.astype(np.float32), semantic=None)
        semantic = np.zeros(self.layout.num_segments, dtype=np.float32)
        seen = is_target_lut[uids[nb:] + 1]
        semantic[self.layout.semantic_segment[seen]] = 1.0
        return Scan(lidar_m=lidar.astype(np.float32), semantic=semantic)


_HIT_UID = itemgetter(0)
_HIT_FRACTION = itemgetter(2)
"""Fields of one ``rayTestBatch`` hit ``(uid, link, fraction, position, normal)``."""


def _runs(values: list[int]) -> list[tuple[int, int]]:
    """Run-length encoding: ``[3, 3, 1] -> [(3, 2), (1, 1)]``."""
    runs: list[tuple[int, int]] = []
    for value in values:
        if runs and runs[-1][0] == value:
            runs[-1] = (value, runs[-1][1] + 1)
        else:
            runs.append((value, 1))
    return runs
