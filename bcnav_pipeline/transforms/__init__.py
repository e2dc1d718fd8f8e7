"""Pure dataset operations on numpy arrays (no I/O): 2 m segmentation and ±45 deg augmentation.

Public API:

* :mod:`.segment`: :func:`segment_human_episode`, :func:`select_planner_decisions`,
  :func:`cut_by_displacement`, :func:`label_displacements`, :func:`take_frames`,
  :class:`Segmentation`.
* :mod:`.augment`: :func:`augment_episode`, :func:`rotate_samples`, :func:`corrective_action`,
  :func:`stack_frames`, :class:`DecisionSamples`, :class:`TrainSamples`.
"""

from bcnav_pipeline.transforms.augment import (
    DecisionSamples,
    TrainSamples,
    augment_episode,
    corrective_action,
    rotate_samples,
    stack_frames,
)
from bcnav_pipeline.transforms.segment import (
    Segmentation,
    cut_by_displacement,
    label_displacements,
    segment_human_episode,
    select_planner_decisions,
    take_frames,
)

__all__ = [
    "DecisionSamples",
    "Segmentation",
    "TrainSamples",
    "augment_episode",
    "corrective_action",
    "cut_by_displacement",
    "label_displacements",
    "rotate_samples",
    "segment_human_episode",
    "select_planner_decisions",
    "stack_frames",
    "take_frames",
]
