"""Segmentation and augmentation applied to whole :class:`~bcnav_pipeline.data.episode.Episode`
lists: the dataset operations of the ``segment`` and ``augment`` stages (pure, no I/O).

Metadata (world, task, start, goal, seed, source) is carried over unchanged; ``extra`` gains
the linkage back to the source episode:

* segmented episodes (one frame per decision; frame k = decision k):
  ``raw_episode_index``, ``decision_raw_frames`` (raw frame of each decision),
  ``segment_end_raw_frames``, ``tail_frames_dropped``, and for human episodes
  ``segment_phase`` (the first segment's start frame; several episodes of one source episode
  are alternative segmentations of the same drive);
* train episodes (frames decision-major: 3 per decision with augmentation, frame type
  ``frame_index % 3``, decision ``frame_index // 3``; with lateral frames a decision's valid
  ones follow its three, and the ``frame_type`` column tells them apart):
  ``segments_episode_index``, ``frames_per_decision`` (main and corrective),
  ``rotation_deg`` and, with lateral frames, ``lateral_frames`` (how many the episode has).

Example (a straight 5 m human drive gives two 2 m decisions, then 6 train frames)::

    >>> import numpy as np
    >>> from bcnav_pipeline.config import ActionParams
    >>> from bcnav_pipeline.data.episode import Episode, EpisodeMetadata
    >>> n = 51
    >>> frames = {"observation.state": np.c_[np.arange(n) * 0.1, np.zeros(n), np.zeros(n)],
    ...           "observation.lidar": np.ones((n, 72)), "observation.semantic": np.zeros((n, 72)),
    ...           "observation.goal": np.c_[np.zeros(n), 6.0 - np.arange(n) * 0.1]}
    >>> meta = EpisodeMetadata("w", "t", (0.0, 0.0, 0.0), (6.0, 0.0), None, "csv")
    >>> seg = segment_human_episodes([Episode(frames, meta)], 2.0, ActionParams())
    >>> seg.episodes[0].frames["action"].ravel().tolist(), seg.tail_frames_dropped
    ([4, 4], 10)
    >>> train = augment_episodes(seg.episodes, ActionParams())
    >>> train[0].frames["frame_type"].ravel().tolist()
    [0, 1, 2, 0, 1, 2]
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from bcnav_pipeline.config import ActionParams
from bcnav_pipeline.constants import (
    ACTION,
    FRAME_TYPE,
    OBS_BEARING_STACK,
    OBS_DISTANCE_STACK,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_LIDAR_STACK,
    OBS_SEMANTIC,
    OBS_SEMANTIC_STACK,
    OBS_STATE,
    RAW_EPISODE_INDEX_KEY,
    SEGMENT_PHASE_KEY,
    WAYPOINT_CLASS,
)
from bcnav_pipeline.data.episode import Episode
from bcnav_pipeline.transforms.augment import (
    FRAME_LATERAL_LEFT,
    FRAME_LATERAL_RIGHT,
    DecisionSamples,
    augment_episode,
)
from bcnav_pipeline.transforms.lateral import LateralFrames
from bcnav_pipeline.transforms.segment import (
    Segmentation,
    segment_human_episode,
    segmentation_phases,
    select_planner_decisions,
    take_frames,
)

DECISION_FRAMES_KEY = "decision_frames"  # metadata.extra of planner raw episodes
OBSERVATION_KEYS = (OBS_STATE, OBS_LIDAR, OBS_SEMANTIC, OBS_GOAL)


@dataclass(frozen=True)
class SegmentResult:
    """Segmented episodes and what was dropped. The counts are those of the first segmentation
    of each source episode (its phase 0); ``samples`` counts every episode's decisions."""

    episodes: list[Episode]
    decisions: int
    tail_frames_dropped: int
    tails_dropped: int  # episodes whose last partial segment was dropped
    episodes_without_decision: int  # source episodes that gave no sample at all
    samples: int


def _decision_episode(ep: Episode, index: int, seg: Segmentation, phase: int | None) -> Episode:
    frames = take_frames({k: ep.frames[k] for k in OBSERVATION_KEYS}, seg.start_index)
    frames[ACTION] = seg.action.reshape(-1, 1).astype(np.int64)
    extra = {
        **ep.metadata.extra,
        RAW_EPISODE_INDEX_KEY: index,
        "decision_raw_frames": seg.start_index.tolist(),
        "segment_end_raw_frames": seg.end_index.tolist(),
        "tail_frames_dropped": int(seg.tail_frames),
    }
    if phase is not None:
        extra[SEGMENT_PHASE_KEY] = phase
    return Episode(frames=frames, metadata=replace(ep.metadata, extra=extra), task=ep.task)


def _collect(episodes: list[Episode], phases: list[dict[int, Segmentation]], phased: bool) -> SegmentResult:
    out = [_decision_episode(ep, i, seg, phase if phased else None)
           for i, (ep, by_phase) in enumerate(zip(episodes, phases))
           for phase, seg in by_phase.items() if seg.num_decisions > 0]
    firsts = [by_phase[0] for by_phase in phases]
    return SegmentResult(
        episodes=out,
        decisions=sum(s.num_decisions for s in firsts),
        tail_frames_dropped=sum(s.tail_frames for s in firsts),
        tails_dropped=sum(1 for s in firsts if s.tail_dropped),
        episodes_without_decision=sum(1 for s in firsts if s.num_decisions == 0),
        samples=sum(len(ep.frames[ACTION]) for ep in out),
    )


def segment_human_episodes(
    episodes: list[Episode], displacement_m: float, actions: ActionParams, all_phases: bool = False
) -> SegmentResult:
    """Control-rate human episodes -> one sample per ``displacement_m`` segment, one decision
    episode per source episode (the paper's segmentation from its first frame), or with
    ``all_phases`` one per segmentation phase (:func:`~bcnav_pipeline.transforms.segment.
    segmentation_phases`), in phase order. ``extra["segment_phase"]`` names the phase."""
    phases = []
    for ep in episodes:
        poses = np.asarray(ep.frames[OBS_STATE], dtype=np.float64)
        first = segment_human_episode(poses, displacement_m, actions)
        starts = segmentation_phases(first) if all_phases else range(1)
        phases.append({0: first} | {j: segment_human_episode(poses, displacement_m, actions, j)
                                    for j in starts[1:]})
    return _collect(episodes, phases, phased=True)


def segment_planner_episodes(episodes: list[Episode]) -> SegmentResult:
    """Control-rate planner episodes -> one sample per recorded decision.

    The decisions are ``metadata.extra["decision_frames"]`` (raw frame indices); the class of a
    decision is the ``waypoint_class`` at its frame. Raises ValueError naming the episode when
    the decision frames are missing or out of range.
    """
    segs = []
    for i, ep in enumerate(episodes):
        frames_idx = ep.metadata.extra.get(DECISION_FRAMES_KEY)
        if frames_idx is None:
            raise ValueError(f"episode {i}: metadata.extra has no {DECISION_FRAMES_KEY!r}")
        n = ep.num_frames
        idx = np.asarray(frames_idx, dtype=np.int64)
        if len(idx) and (idx.min() < 0 or idx.max() >= n or (np.diff(idx) <= 0).any()):
            raise ValueError(f"episode {i}: {DECISION_FRAMES_KEY} must be increasing frame "
                             f"indices within 0..{n - 1}")
        mask = np.zeros(n, dtype=bool)
        mask[idx] = True
        segs.append({0: select_planner_decisions(mask, np.asarray(ep.frames[WAYPOINT_CLASS]).ravel())})
    return _collect(episodes, segs, phased=False)


def decision_samples(ep: Episode) -> DecisionSamples:
    """The arrays of a segmented episode as :class:`DecisionSamples`."""
    goal = np.asarray(ep.frames[OBS_GOAL], dtype=np.float64)
    return DecisionSamples(
        pose_xyyaw=np.asarray(ep.frames[OBS_STATE], dtype=np.float64),
        lidar_m=np.asarray(ep.frames[OBS_LIDAR], dtype=np.float64),
        semantic=np.asarray(ep.frames[OBS_SEMANTIC], dtype=np.float64),
        bearing_rad=goal[:, 0],
        distance_m=goal[:, 1],
        action=np.asarray(ep.frames[ACTION]).reshape(-1).astype(np.int64),
    )


def augment_episodes(
    episodes: list[Episode],
    actions: ActionParams,
    stack_size: int = 2,
    bearing_bins: int = 20,
    rotation_deg: float = 45.0,
    corrective: bool = True,
    lateral: Callable[[Episode, DecisionSamples], tuple[LateralFrames, LateralFrames]] | None = None,
) -> list[Episode]:
    """Segmented episodes -> stacked training episodes (``train_features`` keys), with the
    ±``rotation_deg`` corrective frames of :func:`~bcnav_pipeline.transforms.augment.
    augment_episode` unless ``corrective`` is False, and with ``lateral`` the left and right
    lateral frames it makes of each episode (:mod:`bcnav_pipeline.transforms.lateral`)."""
    out = []
    for i, ep in enumerate(episodes):
        samples = decision_samples(ep)
        t = augment_episode(samples, actions, stack_size, bearing_bins,
                            math.radians(rotation_deg), corrective,
                            None if lateral is None else lateral(ep, samples))
        frames = {
            OBS_STATE: t.pose_xyyaw.astype(np.float32),
            OBS_GOAL: np.stack([t.bearing_rad, t.distance_m], axis=1).astype(np.float32),
            OBS_LIDAR_STACK: t.lidar_stack,
            OBS_SEMANTIC_STACK: t.semantic_stack,
            OBS_BEARING_STACK: t.bearing_bins_stack,
            OBS_DISTANCE_STACK: t.distance_stack,
            ACTION: t.action.reshape(-1, 1),
            FRAME_TYPE: t.frame_type.reshape(-1, 1),
        }
        extra = {
            **ep.metadata.extra,
            "segments_episode_index": i,
            "frames_per_decision": 3 if corrective else 1,
            "rotation_deg": float(rotation_deg) if corrective else 0.0,
        }
        if lateral is not None:
            extra["lateral_frames"] = int(np.isin(t.frame_type, (FRAME_LATERAL_LEFT, FRAME_LATERAL_RIGHT)).sum())
        out.append(Episode(frames=frames, metadata=replace(ep.metadata, extra=extra),
                           task=ep.task))
    return out
