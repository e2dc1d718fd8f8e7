"""ROS 1 (``.bag``) and ROS 2 (a folder with ``metadata.yaml``) bags as recordings, via rosbags.

Topics, picked by message type (or by name when a bag has several of a type):

* ``nav_msgs/msg/Odometry`` (required): one sample per message; time from the header stamp
  (the bag time when the stamp is zero), position ``pose.pose.position.{x,y}`` and yaw from the
  orientation quaternion, in the world frame of the named world.
* ``geometry_msgs/msg/Twist`` or ``TwistStamped`` (optional): v = ``linear.x``, omega =
  ``angular.z``, held from each command to the next (0 before the first). Without one, the
  odometry's own twist is used.
* ``sensor_msgs/msg/LaserScan`` (optional): each scan becomes B beams (beam i at i*360/B deg CCW
  from the heading: the minimum valid range of the rays within half a beam of it, misses and
  invalid ranges read ``max_range_m``); an odometry sample takes the latest scan at or before
  it. The laser frame is assumed to be the robot frame. Without a scan, ingestion re-simulates
  the lidar.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from bcnav_pipeline.demos.recording import Recording, RecordingError, recording_from_arrays

ODOMETRY = "nav_msgs/msg/Odometry"
TWISTS = ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped")
LASER_SCAN = "sensor_msgs/msg/LaserScan"


def is_rosbag(path: Path) -> bool:
    """A ROS 1 ``.bag`` file or a ROS 2 bag folder (holding ``metadata.yaml``)."""
    path = Path(path)
    return (path.is_file() and path.suffix == ".bag") or (
        path.is_dir() and (path / "metadata.yaml").is_file()
    )


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Rotation about z [rad] of a quaternion (ZYX convention).

    >>> round(yaw_from_quaternion(0.0, 0.0, math.sin(0.5), math.cos(0.5)), 12)
    1.0
    """
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def scan_to_beams(
    ranges_m: np.ndarray,
    angle_min_rad: float,
    angle_increment_rad: float,
    range_min_m: float,
    range_max_m: float,
    num_beams: int,
    max_range_m: float,
) -> np.ndarray:
    """One LaserScan as ``num_beams`` ranges (module docstring), float64, clipped to max_range.

    >>> scan_to_beams(np.array([1.0, 2.0, np.inf, 3.0]), 0.0, math.pi / 2, 0.1, 30.0, 4, 10.0)
    array([ 1.,  2., 10.,  3.])
    """
    ranges = np.asarray(ranges_m, dtype=np.float64)
    angles = angle_min_rad + angle_increment_rad * np.arange(len(ranges))
    width = 2 * math.pi / num_beams
    beam = np.mod(np.floor(np.mod(angles, 2 * math.pi) / width + 0.5), num_beams).astype(int)
    valid = np.isfinite(ranges) & (ranges >= range_min_m) & (ranges <= range_max_m)
    out = np.full(num_beams, float(max_range_m))
    np.minimum.at(out, beam[valid], np.minimum(ranges[valid], max_range_m))
    return out


def _stamp_s(msg: Any, bag_time_ns: int) -> float:
    header = getattr(msg, "header", None)
    if header is not None:
        stamp = header.stamp
        if stamp.sec or stamp.nanosec:
            return stamp.sec + stamp.nanosec * 1e-9
    return bag_time_ns * 1e-9


def _pick(connections: list[Any], msgtypes: tuple[str, ...], topic: str | None, path: Path,
          required: bool) -> Any | None:
    found = [c for c in connections if c.msgtype in msgtypes]
    if topic is not None:
        found = [c for c in found if c.topic == topic]
    if not found:
        if required:
            what = f"topic {topic!r} of type " if topic else "a topic of type "
            raise RecordingError(f"{path}: bag has no {what}{' or '.join(msgtypes)}")
        return None
    topics = sorted({c.topic for c in found})
    if len(topics) > 1:
        raise RecordingError(f"{path}: several {msgtypes[0]} topics {topics}; name one")
    return found


def read_rosbag(
    path: Path,
    *,
    world: str,
    task_id: str,
    odom_topic: str | None = None,
    cmd_topic: str | None = None,
    scan_topic: str | None = None,
    num_beams: int = 72,
    max_range_m: float = 10.0,
) -> Recording:
    """Read a ROS 1 or ROS 2 bag (module docstring) as a :class:`Recording` (source rosbag)."""
    from rosbags.highlevel import AnyReader, AnyReaderError
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    odom: list[tuple[float, float, float, float, float, float]] = []
    cmds: list[tuple[float, float, float]] = []
    scans: list[tuple[float, np.ndarray]] = []
    try:
        with AnyReader([path], default_typestore=get_typestore(Stores.ROS2_HUMBLE)) as reader:
            conns = list(reader.connections)
            odom_c = _pick(conns, (ODOMETRY,), odom_topic, path, required=True)
            cmd_c = _pick(conns, TWISTS, cmd_topic, path, required=False) or []
            scan_c = _pick(conns, (LASER_SCAN,), scan_topic, path, required=False) or []
            for conn, time_ns, raw in reader.messages(connections=[*odom_c, *cmd_c, *scan_c]):
                msg = reader.deserialize(raw, conn.msgtype)
                t_s = _stamp_s(msg, time_ns)
                if conn.msgtype == ODOMETRY:
                    p, q = msg.pose.pose.position, msg.pose.pose.orientation
                    tw = msg.twist.twist
                    odom.append((t_s, p.x, p.y, yaw_from_quaternion(q.x, q.y, q.z, q.w),
                                 tw.linear.x, tw.angular.z))
                elif conn.msgtype in TWISTS:
                    tw = msg.twist if conn.msgtype.endswith("Stamped") else msg
                    cmds.append((t_s, tw.linear.x, tw.angular.z))
                else:
                    scans.append((t_s, scan_to_beams(
                        np.asarray(msg.ranges), msg.angle_min, msg.angle_increment,
                        msg.range_min, msg.range_max, num_beams, max_range_m)))
    except (AnyReaderError, FileNotFoundError, KeyError, ValueError) as exc:
        if isinstance(exc, RecordingError):
            raise
        raise RecordingError(f"{path}: cannot read bag: {exc}") from None
    if not odom:
        raise RecordingError(f"{path}: the odometry topic has no messages")
    odom.sort(key=lambda r: r[0])
    data = np.asarray(odom, dtype=np.float64)
    t = data[:, 0]
    if cmds:
        cmds.sort(key=lambda r: r[0])
        c = np.asarray(cmds, dtype=np.float64)
        idx = np.searchsorted(c[:, 0], t, side="right") - 1
        v = np.where(idx >= 0, c[np.clip(idx, 0, None), 1], 0.0)
        omega = np.where(idx >= 0, c[np.clip(idx, 0, None), 2], 0.0)
    else:
        v, omega = data[:, 4], data[:, 5]
    lidar = None
    if scans:
        scans.sort(key=lambda r: r[0])
        st = np.asarray([s[0] for s in scans])
        idx = np.clip(np.searchsorted(st, t, side="right") - 1, 0, len(scans) - 1)
        lidar = np.stack([scans[i][1] for i in idx])
    return recording_from_arrays(
        t, data[:, 1:4], world=world, task_id=task_id, source="rosbag", origin=str(path),
        v_mps=v, omega_radps=omega, lidar_m=lidar,
        extra={"odom_topic": odom_c[0].topic},
    )
