"""Corrective-frame augmentation and m-stacking of decision samples (paper §4.2.1, §3.1).

For every decision sample (the *main* frame) two *corrective* samples are made, as if the robot
had stood at the same place with its heading turned by ``+rotation`` and ``-rotation``
(±45 deg): the features it would have observed, and the action that brings it back onto the
demonstrated path.

Features (:func:`bcnav_pipeline.features.rotate_state`): a heading turned CCW by ``+45 deg``
sees everything 45 deg further clockwise, so beam-indexed vectors roll by ``-45/5 = -9`` bins
(what was dead ahead, beam 0, is now seen by beam 63, on the right); the goal bearing becomes
``wrap(bearing - 45 deg)``; the goal distance is unchanged.

Corrective action (:func:`corrective_action`). The demonstrated action ``c`` points at angle
``theta_c`` in the main robot frame, i.e. world direction ``yaw + theta_c``. After the heading
turned to ``yaw + delta`` the same world direction is at ``theta_c - delta`` in the new robot
frame. The action that resumes the demonstration is therefore the class nearest to
``theta_c - delta``: with 22.5 deg between classes and ``delta = +45 deg`` that is ``c - 2``,
for ``delta = -45 deg`` it is ``c + 2``, clamped to ``0..L-1`` (a direction outside the
±90 deg fan maps to its extreme class, the sharpest turn back toward the path).

Stacking with the corrective-frame rule (m = ``stack_size``): a main sample k stacks
``[main_k, main_{k-1}, ..., main_{k-m+1}]``; a corrective sample k stacks
``[corrective_k, main_{k-1}, ..., main_{k-m+1}]`` (its latest state on top of the m-1 main-frame
states that precede it). Slots before the episode's first decision are all zero (the bearing
slot too, which is then not one-hot). Index 0 is the current state.

Sample order within an episode: decision 0 main, +rot, -rot, decision 1 main, ... (frame type
indices into :data:`bcnav_pipeline.constants.FRAME_TYPES`: 0 main, 1 +rot, 2 -rot). Given
lateral frames (:mod:`bcnav_pipeline.transforms.lateral`), each decision's valid left and right
ones follow its corrective frames (frame types 3 and 4), stacked by the same rule.

Pure numpy, no I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np

from bcnav_pipeline.actions import rotate_class
from bcnav_pipeline.config import ActionParams
from bcnav_pipeline.constants import FRAME_TYPES
from bcnav_pipeline.features import encode_bearing, roll_beams, wrap_angle_rad, yaw_to_shift_bins

if TYPE_CHECKING:
    from bcnav_pipeline.transforms.lateral import LateralFrames

FRAME_MAIN = FRAME_TYPES.index("main")
FRAME_CORRECTIVE_POS = FRAME_TYPES.index("corrective_+45")
FRAME_CORRECTIVE_NEG = FRAME_TYPES.index("corrective_-45")
FRAME_LATERAL_LEFT = FRAME_TYPES.index("lateral_left")
FRAME_LATERAL_RIGHT = FRAME_TYPES.index("lateral_right")


@dataclass(frozen=True)
class DecisionSamples:
    """The decision samples of one episode, in order (row k = decision k).

    ``pose_xyyaw`` (K, 3) world pose [m, m, rad]; ``lidar_m`` (K, B) ranges; ``semantic``
    (K, B) 0/1; ``bearing_rad`` (K,) goal bearing in (-pi, pi]; ``distance_m`` (K,) goal
    distance; ``action`` (K,) int64 waypoint class.
    """

    pose_xyyaw: np.ndarray
    lidar_m: np.ndarray
    semantic: np.ndarray
    bearing_rad: np.ndarray
    distance_m: np.ndarray
    action: np.ndarray

    def __len__(self) -> int:
        return len(self.action)


@dataclass(frozen=True)
class TrainSamples:
    """Stacked training samples of one episode (S = 3K with augmentation, K without).

    ``*_stack`` arrays have the stack on axis 1, index 0 = current: ``lidar_stack`` (S, m, B),
    ``semantic_stack`` (S, m, B), ``bearing_bins_stack`` (S, m, bins), ``distance_stack``
    (S, m). ``pose_xyyaw`` (S, 3) is the (rotated) pose of the current state, ``bearing_rad`` and
    ``distance_m`` (S,) its raw goal features, ``action`` (S,) int64, ``frame_type`` (S,) int64
    index into FRAME_TYPES, ``decision_index`` (S,) int64 the decision k a sample comes from.
    """

    lidar_stack: np.ndarray
    semantic_stack: np.ndarray
    bearing_bins_stack: np.ndarray
    distance_stack: np.ndarray
    pose_xyyaw: np.ndarray
    bearing_rad: np.ndarray
    distance_m: np.ndarray
    action: np.ndarray
    frame_type: np.ndarray
    decision_index: np.ndarray

    def __len__(self) -> int:
        return len(self.action)


def corrective_action(cls: int, yaw_offset_rad: float, actions: ActionParams) -> int:
    """The class that resumes demonstrated action ``cls`` after the heading turned by
    ``yaw_offset_rad`` (CCW positive): nearest class to ``theta_cls - yaw_offset_rad``.

    >>> p = ActionParams()
    >>> [corrective_action(c, math.radians(45), p) for c in range(9)]
    [0, 0, 0, 1, 2, 3, 4, 5, 6]
    >>> [corrective_action(c, math.radians(-45), p) for c in range(9)]
    [2, 3, 4, 5, 6, 7, 8, 8, 8]
    """
    return rotate_class(cls, yaw_offset_rad, actions)


def rotate_samples(
    samples: DecisionSamples, yaw_offset_rad: float, actions: ActionParams
) -> DecisionSamples:
    """Every sample as observed with the heading turned by ``yaw_offset_rad`` (CCW positive):
    beams rolled by ``-yaw/beam_width``, bearing reduced by the offset, distance kept, pose yaw
    increased, action replaced by :func:`corrective_action`.

    >>> lidar = np.zeros((1, 72)); lidar[0, 0] = 1.0
    >>> s = DecisionSamples(np.zeros((1, 3)), lidar, lidar.copy(), np.array([0.0]),
    ...                     np.array([3.0]), np.array([4]))
    >>> r = rotate_samples(s, math.radians(45), ActionParams())
    >>> int(np.argmax(r.lidar_m[0])), round(math.degrees(r.bearing_rad[0]), 6), int(r.action[0])
    (63, -45.0, 2)
    """
    num_beams = samples.lidar_m.shape[-1]
    shift = yaw_to_shift_bins(yaw_offset_rad, num_beams)
    pose = np.array(samples.pose_xyyaw, dtype=np.float64, copy=True)
    if len(pose):
        pose[:, 2] = wrap_angle_rad(pose[:, 2] + yaw_offset_rad)
    bearing = np.asarray(samples.bearing_rad, dtype=np.float64) - yaw_offset_rad
    return DecisionSamples(
        pose_xyyaw=pose,
        lidar_m=roll_beams(samples.lidar_m, shift),
        semantic=roll_beams(samples.semantic, shift),
        bearing_rad=np.atleast_1d(wrap_angle_rad(bearing)).astype(np.float64),
        distance_m=np.array(samples.distance_m, copy=True),
        action=np.array(
            [corrective_action(int(c), yaw_offset_rad, actions) for c in samples.action],
            dtype=np.int64,
        ),
    )


def _encode_bearings(bearing_rad: np.ndarray, bins: int) -> np.ndarray:
    out = np.zeros((len(bearing_rad), bins), dtype=np.float32)
    for k, b in enumerate(bearing_rad):
        out[k] = encode_bearing(float(b), bins)
    return out


def _previous_main(main: np.ndarray, m: int) -> np.ndarray:
    """(K, m-1, ...) the m-1 main-frame rows preceding each row k (zeros before row 0)."""
    k = len(main)
    out = np.zeros((k, m - 1, *main.shape[1:]), dtype=np.float32)
    for lag in range(1, m):
        out[lag:, lag - 1] = main[: k - lag]
    return out


def stack_frames(current: np.ndarray, main: np.ndarray, m: int) -> np.ndarray:
    """(K, m, ...) stacks: ``current[k]`` on top of ``main[k-1], ..., main[k-m+1]``.

    ``current`` is the main frame itself for main samples, a corrective frame otherwise.

    >>> main = np.array([[1.0], [2.0], [3.0]])
    >>> stack_frames(main, main, 2)[:, :, 0].tolist()
    [[1.0, 0.0], [2.0, 1.0], [3.0, 2.0]]
    >>> stack_frames(main + 10, main, 2)[:, :, 0].tolist()
    [[11.0, 0.0], [12.0, 1.0], [13.0, 2.0]]
    """
    if m < 1:
        raise ValueError("stack size m must be >= 1")
    current = np.asarray(current, dtype=np.float32)
    main = np.asarray(main, dtype=np.float32)
    if current.shape != main.shape:
        raise ValueError(f"current {current.shape} and main {main.shape} differ in shape")
    return np.concatenate([current[:, None], _previous_main(main, m)], axis=1)


def _stacked(
    frame: DecisionSamples, main: DecisionSamples, main_bins: np.ndarray, m: int, frame_type: int
) -> TrainSamples:
    bins = main_bins.shape[-1]
    current_bins = main_bins if frame is main else _encode_bearings(frame.bearing_rad, bins)
    k = len(main)
    return TrainSamples(
        lidar_stack=stack_frames(frame.lidar_m, main.lidar_m, m),
        semantic_stack=stack_frames(frame.semantic, main.semantic, m),
        bearing_bins_stack=stack_frames(current_bins, main_bins, m),
        distance_stack=stack_frames(frame.distance_m, main.distance_m, m),
        pose_xyyaw=np.asarray(frame.pose_xyyaw, dtype=np.float64),
        bearing_rad=np.asarray(frame.bearing_rad, dtype=np.float64),
        distance_m=np.asarray(frame.distance_m, dtype=np.float64),
        action=np.asarray(frame.action, dtype=np.int64),
        frame_type=np.full(k, frame_type, dtype=np.int64),
        decision_index=np.arange(k, dtype=np.int64),
    )


def _interleave(parts: list[TrainSamples]) -> TrainSamples:
    """Rows ordered decision-major: (k=0, part 0), (k=0, part 1), ..., (k=1, part 0), ..."""
    merged = {}
    for f in fields(TrainSamples):
        arrays = [getattr(p, f.name) for p in parts]
        stacked = np.stack(arrays, axis=1)  # (K, P, ...)
        merged[f.name] = stacked.reshape(-1, *stacked.shape[2:])
    return TrainSamples(**merged)


def augment_episode(
    samples: DecisionSamples,
    actions: ActionParams,
    stack_size: int = 2,
    bearing_bins: int = 20,
    rotation_rad: float = math.radians(45.0),
    corrective: bool = True,
    lateral: tuple[LateralFrames, LateralFrames] | None = None,
) -> TrainSamples:
    """Stacked training samples of one episode, with ±``rotation_rad`` corrective frames.

    With ``corrective=False`` only the main frames are stacked (an ablation). ``lateral``: the
    episode's left and right lateral frames; their valid rows follow each decision's others.

    >>> lidar = np.tile(np.arange(72.0), (2, 1))
    >>> s = DecisionSamples(np.zeros((2, 3)), lidar, np.zeros((2, 72)), np.zeros(2),
    ...                     np.array([5.0, 3.0]), np.array([4, 8]))
    >>> t = augment_episode(s, ActionParams())
    >>> t.frame_type.tolist(), t.decision_index.tolist(), t.action.tolist()
    ([0, 1, 2, 0, 1, 2], [0, 0, 0, 1, 1, 1], [4, 2, 6, 8, 6, 8])
    >>> t.lidar_stack.shape, t.lidar_stack[1, 0, 0], t.lidar_stack[2, 0, 0]
    ((6, 2, 72), np.float32(9.0), np.float32(63.0))
    >>> t.distance_stack[3:].tolist()
    [[3.0, 5.0], [3.0, 5.0], [3.0, 5.0]]
    """
    main_bins = _encode_bearings(samples.bearing_rad, bearing_bins)
    parts = [_stacked(samples, samples, main_bins, stack_size, FRAME_MAIN)]
    if corrective:
        for offset_rad, frame_type in (
            (rotation_rad, FRAME_CORRECTIVE_POS),
            (-rotation_rad, FRAME_CORRECTIVE_NEG),
        ):
            rotated = rotate_samples(samples, offset_rad, actions)
            parts.append(_stacked(rotated, samples, main_bins, stack_size, frame_type))
    keep = [np.ones(len(samples), dtype=bool)] * len(parts)
    if lateral is not None:
        for frames, frame_type in zip(lateral, (FRAME_LATERAL_LEFT, FRAME_LATERAL_RIGHT), strict=True):
            parts.append(_stacked(frames.samples, samples, main_bins, stack_size, frame_type))
            keep.append(np.asarray(frames.valid, dtype=bool))
    merged = _interleave(parts)
    if lateral is None:
        return merged
    rows = np.flatnonzero(np.stack(keep, axis=1).reshape(-1))
    return TrainSamples(**{f.name: getattr(merged, f.name)[rows] for f in fields(TrainSamples)})
