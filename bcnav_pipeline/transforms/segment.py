"""Decision samples from control-rate episodes (paper §3.4.1, §3.4.2, Fig. 2B-E).

Two ways a decision-rate episode comes out of a control-rate one:

* **human** (teleop, scripted, pose logs): the trajectory is cut into consecutive segments of
  ``displacement_m`` (2.0 m) straight-line displacement. A segment starts at raw frame ``s`` and
  ends at the first later frame ``e`` whose position is at least ``displacement_m`` away from
  frame ``s``; the next segment starts at ``e``. The sample is the state at ``s`` and the class
  whose waypoint is most similar to the displacement ``p[e] - p[s]`` seen in the robot frame of
  ``s`` (:func:`bcnav_pipeline.actions.nearest_class`). Frames after the last full segment (the
  *tail*, less than ``displacement_m`` from its start) give no sample and are counted.
  The paper starts the first segment at the recording's first frame; any later start frame
  up to that segment's end (a *phase*, :func:`segmentation_phases`) cuts the same drive into
  other, equally valid segments (not in the paper; see the ``segment`` stage).
* **planner**: one sample per recorded decision (frames whose decision marker is set), with the
  class the planner chose there.

Pure numpy, no I/O. Works like lerobot's ``dataset_tools`` operations: arrays in, arrays out.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from bcnav_pipeline.actions import nearest_class, world_to_robot
from bcnav_pipeline.config import ActionParams


@dataclass(frozen=True)
class Segmentation:
    """Decision samples of one episode, in order (decision k is row k).

    ``start_index[k]`` is the raw frame whose state is sample k, ``end_index[k]`` the raw frame
    where its segment ended (for planner decisions: the next decision, or the last frame),
    ``action[k]`` its waypoint class (int64). ``tail_frames`` raw frames after the last full
    segment were dropped (0 when none).
    """

    start_index: np.ndarray
    end_index: np.ndarray
    action: np.ndarray
    tail_frames: int

    @property
    def num_decisions(self) -> int:
        return len(self.start_index)

    @property
    def tail_dropped(self) -> bool:
        return self.tail_frames > 0


def cut_by_displacement(
    positions_xy_m: np.ndarray, displacement_m: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """Consecutive segments of at least ``displacement_m`` straight-line displacement.

    Returns ``(starts, ends, tail_frames)``: raw frame indices (int64) of every full segment's
    first and last frame (``ends[k] == starts[k + 1]``) and the number of frames after the last
    full segment.

    >>> xy = np.array([[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [5, 0]], dtype=float)
    >>> starts, ends, tail = cut_by_displacement(xy, 2.0)
    >>> starts.tolist(), ends.tolist(), tail
    ([0, 2], [2, 4], 1)
    """
    xy = np.asarray(positions_xy_m, dtype=np.float64).reshape(-1, 2)
    if displacement_m <= 0:
        raise ValueError(f"displacement_m must be positive, got {displacement_m}")
    starts: list[int] = []
    ends: list[int] = []
    start = 0
    n = len(xy)
    while start < n - 1:
        dist_m = np.linalg.norm(xy[start + 1 :] - xy[start], axis=1)
        reached = np.flatnonzero(dist_m >= displacement_m)
        if len(reached) == 0:
            break
        end = start + 1 + int(reached[0])
        starts.append(start)
        ends.append(end)
        start = end
    tail_frames = max(0, n - 1 - start) if n else 0
    return np.asarray(starts, dtype=np.int64), np.asarray(ends, dtype=np.int64), tail_frames


def label_displacements(
    poses_xyyaw: np.ndarray, starts: np.ndarray, ends: np.ndarray, actions: ActionParams
) -> np.ndarray:
    """Class of each segment: the waypoint most similar to ``p[end] - p[start]`` in the robot
    frame of ``p[start]`` (int64, shape (K,)).

    >>> poses = np.array([[0, 0, 0], [2, 2, 0], [2, 2, np.pi / 2], [0, 4, np.pi / 2]], float)
    >>> label_displacements(poses, np.array([0, 2]), np.array([1, 3]), ActionParams()).tolist()
    [6, 6]
    """
    poses = np.asarray(poses_xyyaw, dtype=np.float64)
    out = np.empty(len(starts), dtype=np.int64)
    for k, (s, e) in enumerate(zip(starts, ends, strict=True)):
        out[k] = nearest_class(world_to_robot(poses[e, :2], poses[s]), actions)
    return out


def segment_human_episode(
    poses_xyyaw: np.ndarray, displacement_m: float, actions: ActionParams, phase: int = 0
) -> Segmentation:
    """Human episode -> decision samples by ``displacement_m`` segments (module docstring),
    the first segment starting at frame ``phase`` (the paper's segmentation: 0). Indices are
    frames of the whole episode.

    >>> poses = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 1, 0], [4, 2, 0], [4.5, 2, 0]])
    >>> seg = segment_human_episode(poses, 2.0, ActionParams())
    >>> seg.start_index.tolist(), seg.end_index.tolist(), seg.action.tolist(), seg.tail_frames
    ([0, 2], [2, 4], [4, 6], 1)
    >>> segment_human_episode(poses, 2.0, ActionParams(), phase=1).start_index.tolist()
    [1]
    """
    poses = np.asarray(poses_xyyaw, dtype=np.float64)
    starts, ends, tail = cut_by_displacement(poses[phase:, :2], displacement_m)
    starts, ends = starts + phase, ends + phase
    return Segmentation(
        start_index=starts,
        end_index=ends,
        action=label_displacements(poses, starts, ends, actions),
        tail_frames=tail,
    )


def segmentation_phases(first: Segmentation) -> range:
    """Every start frame that gives a different segmentation of the same drive: from the
    recording's first frame up to (not including) the end of the first segment that starts
    there; from that frame on the cuts would repeat the first segmentation's.

    >>> poses = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 1, 0], [4, 2, 0], [4.5, 2, 0]])
    >>> segmentation_phases(segment_human_episode(poses, 2.0, ActionParams()))
    range(0, 2)
    """
    if first.num_decisions == 0:
        return range(1)
    return range(int(first.end_index[0]))


def select_planner_decisions(decision_mask: np.ndarray, waypoint_class: np.ndarray) -> Segmentation:
    """Planner episode -> one sample per frame whose decision marker is set.

    ``waypoint_class[i]`` is the class active at raw frame i; the sample of a decision takes
    the class at its own frame. A decision's segment ends at the next decision (the last one at
    the final frame). Nothing is dropped (``tail_frames == 0``).

    >>> mask = np.array([1, 0, 0, 1, 0, 1, 0], dtype=bool)
    >>> cls = np.array([4, 4, 4, 5, 5, 3, 3])
    >>> seg = select_planner_decisions(mask, cls)
    >>> seg.start_index.tolist(), seg.end_index.tolist(), seg.action.tolist()
    ([0, 3, 5], [3, 5, 6], [4, 5, 3])
    """
    mask = np.asarray(decision_mask).reshape(-1).astype(bool)
    classes = np.asarray(waypoint_class).reshape(-1)
    if len(classes) != len(mask):
        raise ValueError(f"decision mask has {len(mask)} frames, classes {len(classes)}")
    starts = np.flatnonzero(mask).astype(np.int64)
    ends = np.append(starts[1:], max(len(mask) - 1, 0)).astype(np.int64)[: len(starts)]
    return Segmentation(
        start_index=starts,
        end_index=ends,
        action=classes[starts].astype(np.int64),
        tail_frames=0,
    )


def take_frames(columns: dict[str, np.ndarray], indices: np.ndarray) -> dict[str, np.ndarray]:
    """Rows ``indices`` of every column (a new dict of arrays).

    >>> take_frames({"a": np.arange(5)}, np.array([0, 3]))["a"].tolist()
    [0, 3]
    """
    idx = np.asarray(indices, dtype=np.int64)
    return {key: np.asarray(value)[idx] for key, value in columns.items()}
