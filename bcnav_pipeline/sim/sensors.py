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
from numba import njit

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
    """The rays of a layout as ``rayTestBatch`` reads them, and raw hits into a :class:`Scan`.

    The rays stay in the robot frame: the simulation moves a sensor-frame body to the robot's
    pose and casts them relative to it (``parentObjectUniqueId``), so pybullet turns them into
    world points in C++. The start and end lists are built once (:meth:`robot_frame_rays`):
    building new Python sequences per scan, and freeing them after, used to cost a fifth of a
    scan.
    """

    def __init__(self, layout: RayLayout, lidar_max_range_m: float) -> None:
        self.layout = layout
        self.lidar_max_range_m = lidar_max_range_m
        origins = layout.origins
        ends = origins + layout.directions * layout.lengths_m[:, None]
        self._rays = (origins.tolist(), ends.tolist())
        nb = layout.num_beams
        self._lidar_rays = (self._rays[0][:nb], self._rays[1][:nb])

    def robot_frame_rays(self, lidar_only: bool = False) -> tuple[list, list]:
        """Ray starts and ends ``[x, y, z]`` in the robot frame (x forward, y left, z up);
        ``lidar_only``: the first ``num_beams`` rays only. The same lists every call: do not
        modify them."""
        return self._lidar_rays if lidar_only else self._rays

    def readout(
        self,
        hits: tuple,
        is_target_lut: np.ndarray,
        noise_std_m: float = 0.0,
        rng: np.random.Generator | None = None,
    ) -> Scan:
        """Convert ``rayTestBatch`` results into a :class:`Scan` (noise only on lidar hits).
        ``hits`` of the lidar rays only (``robot_frame_rays(lidar_only=True)``) give a scan with
        ``semantic=None``."""
        nb = self.layout.num_beams
        lidar_only = len(hits) == nb
        uids = np.fromiter(map(_HIT_UID, hits), dtype=np.int64,
                           count=nb if lidar_only else self.layout.num_rays)
        fractions = np.fromiter(map(_HIT_FRACTION, islice(hits, nb)), dtype=np.float64, count=nb)
        noise = _NO_NOISE
        if noise_std_m > 0.0:
            assert rng is not None
            noise = rng.normal(0.0, noise_std_m, _count_hits(uids, nb))
        lidar32, semantic = _assemble(uids, fractions, noise, self.lidar_max_range_m,
                                      is_target_lut, self.layout.semantic_segment,
                                      self.layout.num_segments, lidar_only)
        return Scan(lidar_m=lidar32, semantic=None if lidar_only else semantic)


_NO_NOISE = np.zeros(0)


@njit(cache=True, nogil=True)
def _count_hits(uids: np.ndarray, num_beams: int) -> int:
    count = 0
    for i in range(num_beams):
        if uids[i] >= 0:
            count += 1
    return count


@njit(cache=True, nogil=True)
def _assemble(uids: np.ndarray, fractions: np.ndarray, noise: np.ndarray, max_range_m: float,
              is_target_lut: np.ndarray, segment: np.ndarray, num_segments: int,
              lidar_only: bool) -> tuple[np.ndarray, np.ndarray]:
    """:meth:`RayCaster.readout`'s arithmetic in one compiled call: ranges plus the noise, in
    beam order, on the beams that hit, clipped to ``[0, max_range_m]``, as float32; the
    semantic vector (empty when ``lidar_only``). ``noise`` is empty when there is none. The
    readable numpy reference is ``tests/oracles/scan_readout.py``."""
    nb = fractions.shape[0]
    lidar = np.empty(nb, dtype=np.float32)
    drawn = 0
    for i in range(nb):
        r = fractions[i] * max_range_m
        if noise.shape[0] > 0:
            if uids[i] >= 0:
                r += noise[drawn]
                drawn += 1
            r = min(max(r, 0.0), max_range_m)  # np.clip
        lidar[i] = np.float32(r)
    semantic = np.zeros(0 if lidar_only else num_segments, dtype=np.float32)
    if not lidar_only:
        for j in range(uids.shape[0] - nb):
            if is_target_lut[uids[nb + j] + 1]:
                semantic[segment[j]] = 1.0
    return lidar, semantic


_HIT_UID = itemgetter(0)
_HIT_FRACTION = itemgetter(2)
"""Fields of one ``rayTestBatch`` hit ``(uid, link, fraction, position, normal)``."""
