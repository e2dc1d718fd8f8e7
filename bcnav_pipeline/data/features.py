"""LeRobot feature specifications of the three kinds of bcnav datasets (DESIGN §2).

A feature spec maps a key to ``{"dtype", "shape", "names"}`` exactly as
``LeRobotDataset.create(features=...)`` expects. LeRobot adds its default columns
(``timestamp``, ``frame_index``, ``episode_index``, ``index``, ``task_index``) itself.

Example::

    >>> spec = raw_features(num_beams=72)
    >>> spec["observation.lidar"]["shape"]
    (72,)
"""

from __future__ import annotations

from typing import Any

from bcnav_pipeline.constants import (
    ACTION,
    FRAME_TYPE,
    FRAME_TYPES,
    NUM_BEAMS,
    OBS_BEARING_STACK,
    OBS_DISTANCE_STACK,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_LIDAR_STACK,
    OBS_SEMANTIC,
    OBS_SEMANTIC_STACK,
    OBS_STATE,
    WAYPOINT_CLASS,
)

FeatureSpec = dict[str, dict[str, Any]]

#: Unit / meaning of every bcnav feature key, shown by ``bcnav dataset info`` and the card.
FEATURE_UNITS: dict[str, str] = {
    OBS_STATE: "x [m], y [m], yaw [rad] in the world frame",
    OBS_LIDAR: "ranges [m]; beam i at i*360/n deg CCW from the heading",
    OBS_SEMANTIC: "1.0 where a target-labelled object is seen in segment i, else 0.0",
    OBS_GOAL: "goal bearing [rad] (CCW from heading), goal distance [m]",
    ACTION: "raw: v [m/s], omega [rad/s]; decision/train: waypoint class index",
    WAYPOINT_CLASS: "waypoint class index active at this control frame",
    OBS_LIDAR_STACK: "stacked lidar ranges [m]; row 0 current, row 1 previous",
    OBS_SEMANTIC_STACK: "stacked semantic vectors; row 0 current, row 1 previous",
    OBS_BEARING_STACK: "stacked goal-bearing bin encodings; row 0 current, row 1 previous",
    OBS_DISTANCE_STACK: "stacked goal distances [m]; index 0 current, 1 previous",
    FRAME_TYPE: "index into " + ", ".join(FRAME_TYPES),
    "timestamp": "time since episode start [s]",
    "frame_index": "frame number within the episode",
    "episode_index": "episode number",
    "index": "global frame number",
    "task_index": "index into meta/tasks.parquet",
}


def _float(shape: tuple[int, ...], names: list[str] | None = None) -> dict[str, Any]:
    return {"dtype": "float32", "shape": shape, "names": names}


def _int(shape: tuple[int, ...], names: list[str] | None = None) -> dict[str, Any]:
    return {"dtype": "int64", "shape": shape, "names": names}


def _observations(num_beams: int) -> FeatureSpec:
    return {
        OBS_STATE: _float((3,), ["x_m", "y_m", "yaw_rad"]),
        OBS_LIDAR: _float((num_beams,)),
        OBS_SEMANTIC: _float((num_beams,)),
        OBS_GOAL: _float((2,), ["bearing_rad", "distance_m"]),
    }


def raw_features(num_beams: int = NUM_BEAMS) -> FeatureSpec:
    """Control-rate episodes: observations, commanded (v, omega) and the active waypoint class."""
    _check_positive(num_beams=num_beams)
    return {
        **_observations(num_beams),
        ACTION: _float((2,), ["v_mps", "omega_radps"]),
        WAYPOINT_CLASS: _int((1,), ["waypoint_class"]),
    }


def decision_features(num_beams: int = NUM_BEAMS) -> FeatureSpec:
    """One frame per 2 m decision: observations and the chosen waypoint class as the action."""
    _check_positive(num_beams=num_beams)
    return {**_observations(num_beams), ACTION: _int((1,), ["waypoint_class"])}


def train_features(
    stack_size: int = 2,
    bearing_bins: int = 20,
    num_beams: int = NUM_BEAMS,
    include_state: bool = True,
) -> FeatureSpec:
    """Training samples: explicit m-stacked arrays, the waypoint class and the frame type.

    ``include_state`` keeps ``observation.state`` and ``observation.goal`` (current values,
    useful for plots and provenance); the model reads only the ``*_stack`` arrays.
    """
    _check_positive(stack_size=stack_size, bearing_bins=bearing_bins, num_beams=num_beams)
    spec: FeatureSpec = {}
    if include_state:
        spec[OBS_STATE] = _float((3,), ["x_m", "y_m", "yaw_rad"])
        spec[OBS_GOAL] = _float((2,), ["bearing_rad", "distance_m"])
    spec.update(
        {
            OBS_LIDAR_STACK: _float((stack_size, num_beams)),
            OBS_SEMANTIC_STACK: _float((stack_size, num_beams)),
            OBS_BEARING_STACK: _float((stack_size, bearing_bins)),
            OBS_DISTANCE_STACK: _float((stack_size,)),
            ACTION: _int((1,), ["waypoint_class"]),
            FRAME_TYPE: _int((1,), ["frame_type"]),
        }
    )
    return spec


def normalize_spec(features: FeatureSpec) -> FeatureSpec:
    """A copy with tuple shapes (info.json stores lists) and ``names`` present."""
    out: FeatureSpec = {}
    for key, ft in features.items():
        out[key] = {**ft, "shape": tuple(int(d) for d in ft["shape"]), "names": ft.get("names")}
    return out


def _check_positive(**values: int) -> None:
    for name, value in values.items():
        if int(value) < 1:
            raise ValueError(f"{name} must be >= 1, got {value}")
