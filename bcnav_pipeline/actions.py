"""The discrete action space of the BC module (paper §3.2, Fig. 2A) and frame conversions.

``L = params.num_waypoints`` (9) waypoints lie on a semicircle of radius ``params.radius_m``
(2.0 m) in front of the robot, evenly spaced over ``params.span_deg`` (180 deg) and centred on
the heading. Robot frame: x forward, y left, angles CCW positive. With the defaults::

    class   0     1      2     3      4    5     6     7     8
    angle  -90  -67.5  -45  -22.5    0  22.5   45  67.5   90   [deg]
           right                   ahead                 left

Poses are ``(x_m, y_m, yaw_rad)`` in the world frame. Pure numpy, no I/O.
"""

from __future__ import annotations

import math

import numpy as np

from bcnav_pipeline.config import ActionParams

_TIE_TOL_RAD = 1e-9


def waypoint_angles_rad(params: ActionParams) -> np.ndarray:
    """Angles of the L waypoints in the robot frame [rad], ascending (class 0 = rightmost)."""
    half_rad = math.radians(params.span_deg) / 2.0
    return np.linspace(-half_rad, half_rad, params.num_waypoints)


def robot_waypoints(params: ActionParams) -> np.ndarray:
    """All L waypoints in the robot frame, shape (L, 2), x forward, y left [m]."""
    angles = waypoint_angles_rad(params)
    return params.radius_m * np.stack([np.cos(angles), np.sin(angles)], axis=1)


def _check_class(cls: int, params: ActionParams) -> int:
    cls = int(cls)
    if not 0 <= cls < params.num_waypoints:
        raise ValueError(f"waypoint class {cls} outside 0..{params.num_waypoints - 1}")
    return cls


def class_to_robot_waypoint(cls: int, params: ActionParams) -> np.ndarray:
    """The waypoint of class ``cls`` in the robot frame, shape (2,) [m]."""
    return robot_waypoints(params)[_check_class(cls, params)]


# The frame changes are written out element by element rather than as a 2x2 matrix product: a
# product goes through BLAS, whose kernel (and use of fused multiply-adds) depends on the CPU,
# so its last bits would too. These formulas give the same floats everywhere, and the scalar
# form (robot_point_to_world) the same floats as the array form.


def robot_point_to_world(px_m: float, py_m: float, x_m: float, y_m: float, yaw_rad: float
                         ) -> tuple[float, float]:
    """One robot-frame point to the world frame of a robot at ``(x_m, y_m, yaw_rad)``."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return px_m * c - py_m * s + x_m, px_m * s + py_m * c + y_m


def robot_to_world(points_xy: np.ndarray, pose_xyyaw: np.ndarray) -> np.ndarray:
    """Robot-frame points (2,) or (N, 2) [m] to world-frame points of the same shape."""
    pts = np.asarray(points_xy, dtype=np.float64)
    x, y, yaw = (float(v) for v in pose_xyyaw)
    c, s = math.cos(yaw), math.sin(yaw)
    px, py = pts[..., 0], pts[..., 1]
    return np.stack([px * c - py * s + x, px * s + py * c + y], axis=-1)


def world_to_robot(points_xy: np.ndarray, pose_xyyaw: np.ndarray) -> np.ndarray:
    """World-frame points (2,) or (N, 2) [m] to the robot frame of ``pose_xyyaw``."""
    pts = np.asarray(points_xy, dtype=np.float64)
    x, y, yaw = (float(v) for v in pose_xyyaw)
    c, s = math.cos(yaw), math.sin(yaw)
    dx, dy = pts[..., 0] - x, pts[..., 1] - y
    return np.stack([dx * c + dy * s, dy * c - dx * s], axis=-1)


def class_to_world_waypoint(cls: int, pose_xyyaw: np.ndarray, params: ActionParams) -> np.ndarray:
    """The waypoint of class ``cls`` for a robot at ``pose_xyyaw``, in the world frame (2,)."""
    return robot_to_world(class_to_robot_waypoint(cls, params), pose_xyyaw)


def _wrapped_abs_diff(a_rad: np.ndarray, b_rad: np.ndarray) -> np.ndarray:
    d = np.asarray(a_rad) - np.asarray(b_rad)
    return np.abs(np.arctan2(np.sin(d), np.cos(d)))


def nearest_class_to_angle(angle_rad: float, params: ActionParams) -> int:
    """Class whose waypoint angle is nearest to ``angle_rad`` (wrapped difference).

    Ties (an angle exactly half-way between two waypoints, within 1e-9 rad) go to the waypoint
    nearer to straight ahead (smaller ``|angle|``); the one remaining tie, a direction exactly
    behind the robot with a 180 deg span (equidistant from -90 and +90 deg), goes to class 0
    (turn right). Angles outside the span map to the extreme class on their side.
    """
    angles = waypoint_angles_rad(params)
    diff = _wrapped_abs_diff(angle_rad, angles)
    best = diff.min()
    candidates = np.flatnonzero(diff <= best + _TIE_TOL_RAD)
    if len(candidates) == 1:
        return int(candidates[0])
    abs_angles = np.abs(angles[candidates])
    nearest_ahead = candidates[abs_angles <= abs_angles.min() + _TIE_TOL_RAD]
    return int(nearest_ahead[0])


def nearest_class(displacement_robot_xy: np.ndarray, params: ActionParams) -> int:
    """Class whose waypoint is most similar, by direction, to a robot-frame displacement.

    Similarity is the wrapped angular difference between ``atan2(dy, dx)`` and the waypoint
    angles (the waypoint radius plays no role). Ties: see :func:`nearest_class_to_angle`.
    A zero displacement returns the straight-ahead class ``L // 2``.
    """
    dx, dy = (float(v) for v in np.asarray(displacement_robot_xy).reshape(2))
    if dx == 0.0 and dy == 0.0:
        return params.num_waypoints // 2
    return nearest_class_to_angle(math.atan2(dy, dx), params)


def nearest_class_world(target_world_xy: np.ndarray, pose_xyyaw: np.ndarray, params: ActionParams) -> int:
    """Class nearest to a world-frame target point seen from ``pose_xyyaw``."""
    return nearest_class(world_to_robot(target_world_xy, pose_xyyaw), params)


def rotate_class(cls: int, yaw_offset_rad: float, params: ActionParams) -> int:
    """The class pointing where ``cls`` pointed after the robot's heading turns by
    ``yaw_offset_rad`` (CCW positive): the nearest class to ``angle(cls) - yaw_offset_rad``.

    E.g. with the defaults, ``rotate_class(4, +pi/4) == 2`` (the robot turned 45 deg left, so
    the old "ahead" waypoint is now 45 deg to its right). Results clamp to the span's ends.
    """
    angle = waypoint_angles_rad(params)[_check_class(cls, params)] - yaw_offset_rad
    return nearest_class_to_angle(angle, params)
