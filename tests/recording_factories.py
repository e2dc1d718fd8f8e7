"""Factories for recorded human demonstrations in the formats the ingest reads.

Usage::

    from recording_factories import write_bag
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def write_bag(path: Path, ros1: bool, with_twist: bool = True, with_scan: bool = True) -> None:
    """A ROS 1 or ROS 2 bag: 3 s of /odom at 10 Hz (0.8 m/s along +x from (1, 1)), /cmd_vel
    and a /scan every 0.5 s unless left out."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    T = store.types
    Time, Header = T["builtin_interfaces/msg/Time"], T["std_msgs/msg/Header"]
    Vec, Quat, Point = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"], \
        T["geometry_msgs/msg/Point"]
    Pose, PoseCov = T["geometry_msgs/msg/Pose"], T["geometry_msgs/msg/PoseWithCovariance"]
    Twist, TwistCov = T["geometry_msgs/msg/Twist"], T["geometry_msgs/msg/TwistWithCovariance"]
    Odom, Scan = T["nav_msgs/msg/Odometry"], T["sensor_msgs/msg/LaserScan"]
    if ros1:
        from rosbags.rosbag1 import Writer
        writer = Writer(path)
        ser = store.serialize_ros1
        hdr = lambda s, ns: Header(seq=0, stamp=Time(sec=s, nanosec=ns), frame_id="odom")
    else:
        from rosbags.rosbag2 import Writer
        writer = Writer(path, version=9)
        ser = store.serialize_cdr
        hdr = lambda s, ns: Header(stamp=Time(sec=s, nanosec=ns), frame_id="odom")
    with writer:
        c_odom = writer.add_connection("/odom", Odom.__msgtype__, typestore=store)
        c_cmd = writer.add_connection("/cmd_vel", Twist.__msgtype__, typestore=store)
        c_scan = writer.add_connection("/scan", Scan.__msgtype__, typestore=store)
        for k in range(31):  # 3 s at 10 Hz, 0.8 m/s along +x from (1, 1), yaw 0
            t_ns = 100 + k * 100_000_000
            s, ns = divmod(t_ns, 1_000_000_000)
            yaw = 0.0
            pose = Pose(position=Point(x=1.0 + 0.08 * k, y=1.0, z=0.0),
                        orientation=Quat(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))
            odom = Odom(header=hdr(s, ns), child_frame_id="base_link",
                        pose=PoseCov(pose=pose, covariance=np.zeros(36)),
                        twist=TwistCov(twist=Twist(linear=Vec(x=0.7, y=0.0, z=0.0),
                                                   angular=Vec(x=0.0, y=0.0, z=0.0)),
                                       covariance=np.zeros(36)))
            writer.write(c_odom, t_ns, ser(odom, Odom.__msgtype__))
            if with_twist:
                cmd = Twist(linear=Vec(x=0.8, y=0.0, z=0.0), angular=Vec(x=0.0, y=0.0, z=0.1))
                writer.write(c_cmd, t_ns, ser(cmd, Twist.__msgtype__))
            if with_scan and k % 5 == 0:
                scan = Scan(header=hdr(s, ns), angle_min=0.0, angle_max=2 * math.pi,
                            angle_increment=math.radians(5), time_increment=0.0, scan_time=0.1,
                            range_min=0.1, range_max=30.0,
                            ranges=np.full(72, 2.0 + k / 10, dtype=np.float32),
                            intensities=np.zeros(0, dtype=np.float32))
                writer.write(c_scan, t_ns, ser(scan, Scan.__msgtype__))
