"""Demonstrations: the planner demonstrator (``planner``), the scripted human stand-in
(``scripted``), keyboard teleop (``teleop``), and real recordings (``pose_log`` CSV/Parquet,
``rosbag_log`` ROS 1/2 bags, folder ``layout``), their validation (``validate``), resampling
(``resample``) and re-simulation into raw episodes (``ingest``, ``jobs``, ``suite``).

Modules are imported on demand (pybullet and rosbags load only when used).
"""
