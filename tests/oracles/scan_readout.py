"""A scan's readout in numpy: the reference of :meth:`RayCaster.readout`'s compiled
arithmetic (``bcnav_pipeline.sim.sensors._assemble``)."""

from __future__ import annotations

import numpy as np

from bcnav_pipeline.sim.sensors import RayLayout, Scan


def reference_readout(layout: RayLayout, lidar_max_range_m: float, hits: tuple,
                      is_target_lut: np.ndarray, noise_std_m: float = 0.0,
                      rng: np.random.Generator | None = None) -> Scan:
    """``rayTestBatch`` results ``(uid, link, fraction, position, normal)`` as a scan: the
    lidar ranges (Gaussian noise on the beams that hit, in beam order, then clipped to
    ``[0, max range]``) and, unless only the lidar rays were cast, the semantic segments whose
    rays first hit a target (``is_target_lut[uid + 1]``)."""
    nb = layout.num_beams
    uids = np.array([hit[0] for hit in hits], dtype=np.int64)
    lidar = np.array([hit[2] for hit in hits[:nb]], dtype=np.float64) * lidar_max_range_m
    if noise_std_m > 0.0:
        assert rng is not None
        hit = uids[:nb] >= 0
        lidar[hit] += rng.normal(0.0, noise_std_m, np.count_nonzero(hit))
        np.clip(lidar, 0.0, lidar_max_range_m, out=lidar)
    if len(hits) == nb:
        return Scan(lidar_m=lidar.astype(np.float32), semantic=None)
    semantic = np.zeros(layout.num_segments, dtype=np.float32)
    seen = is_target_lut[uids[nb:] + 1]
    semantic[layout.semantic_segment[seen]] = 1.0
    return Scan(lidar_m=lidar.astype(np.float32), semantic=semantic)
