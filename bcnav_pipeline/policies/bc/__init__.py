"""The proposed behaviour-cloning waypoint classifier (paper §3.3)."""
