"""Feature keys, frame types and episode-metadata fields, named once for the whole package."""

# LeRobot feature keys (DESIGN §2).
OBS_STATE = "observation.state"  # (3,) x [m], y [m], yaw [rad] in the world frame
OBS_LIDAR = "observation.lidar"  # (72,) ranges [m], beam i at i*5 deg CCW from the heading
OBS_SEMANTIC = "observation.semantic"  # (72,) 1.0 where a target-labelled object is seen
OBS_GOAL = "observation.goal"  # (2,) bearing [rad], distance [m] to the goal
ACTION = "action"  # raw: (2,) v [m/s], omega [rad/s]; decision: (1,) int64 waypoint class
WAYPOINT_CLASS = "waypoint_class"  # (1,) int64, the class active at a raw control frame

# Stacked (m=2) arrays written by `augment`: index 0 is the current state, 1 the previous.
OBS_LIDAR_STACK = "observation.lidar_stack"  # (m, 72)
OBS_SEMANTIC_STACK = "observation.semantic_stack"  # (m, 72)
OBS_BEARING_STACK = "observation.bearing_bins_stack"  # (m, 20)
OBS_DISTANCE_STACK = "observation.distance_stack"  # (m,)
FRAME_TYPE = "frame_type"  # (1,) int64 index into FRAME_TYPES

FRAME_TYPES = ("main", "corrective_+45", "corrective_-45", "lateral_left", "lateral_right")

SOURCES = ("planner", "scripted", "teleop", "rosbag", "csv", "rollout")

# Episode metadata that must survive every stage.
EPISODE_METADATA_FIELDS = ("world", "task_id", "start", "goal", "seed", "source")

# metadata.extra of segmented episodes: the raw episode they were cut from, and (human
# episodes) the start frame of their first segment; episodes of one raw episode with different
# phases are alternative segmentations of the same drive.
RAW_EPISODE_INDEX_KEY = "raw_episode_index"
SEGMENT_PHASE_KEY = "segment_phase"

CONTROL_RATE_HZ_DEFAULT = 10
NUM_BEAMS = 72
NUM_WAYPOINTS = 9
