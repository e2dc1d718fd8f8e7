"""Left-right mirror images of training rows: each demonstration as it would have been recorded
in the world reflected across the robot's heading.

Why: a rule such as "give target-labelled obstacles a wide berth, on the side you were already
passing" has no side of its own, but a dozen demonstrations in three tasks pass most targets on
one side, and a learner takes that share for part of the rule. Adding the mirror image of every
row makes the fine-tuning data side-balanced without asking the demonstrator for more drives.
It is wrong for a rule that does prefer a side ("keep targets on your right"): turn it off
(``train.finetune.mirror: false``) for those. Not in the paper (its augmentation is the ±45 deg
corrective frames of :mod:`bcnav_pipeline.transforms.augment`).

The reflection, in the robot frame (x forward, y left, angles CCW from the heading):

* beam-indexed vectors (lidar, semantic segments, and the goal-bearing bins, all indexed by the
  angle ``i * 360 / n`` deg): index ``i`` <- index ``-i mod n``;
* goal bearing ``b`` -> ``-b`` (the distance is kept);
* waypoint class ``k`` of ``L`` (a fan symmetric about the heading) -> ``L - 1 - k``;
* velocity command ``(v, omega)`` -> ``(v, -omega)``;
* a corrective frame of heading ``+45 deg`` becomes one of ``-45 deg`` and vice versa, a
  lateral frame shifted to the left one shifted to the right.

The mirror of the mirror is the row itself. Example::

    >>> import torch
    >>> lidar = torch.tensor([[1.0, 2.0, 3.0, 4.0]])  # 4 beams: ahead, left, behind, right
    >>> mirror_beams(lidar).tolist()
    [[1.0, 4.0, 3.0, 2.0]]
"""

from __future__ import annotations

import math

import torch

from bcnav_pipeline.constants import (
    ACTION,
    FRAME_TYPE,
    FRAME_TYPES,
    OBS_BEARING_STACK,
    OBS_DISTANCE_STACK,
    OBS_GOAL,
    OBS_LIDAR,
    OBS_LIDAR_STACK,
    OBS_SEMANTIC,
    OBS_SEMANTIC_STACK,
)
from bcnav_pipeline.training.data import FrameTable, TrainingDataError

BEAM_INDEXED = (OBS_LIDAR, OBS_SEMANTIC, OBS_LIDAR_STACK, OBS_SEMANTIC_STACK, OBS_BEARING_STACK)
UNCHANGED = (OBS_DISTANCE_STACK,)
_MIRROR_PAIRS = (("corrective_+45", "corrective_-45"), ("lateral_left", "lateral_right"))
#: the frame type of each frame type's mirror image, indexed by frame type
MIRRORED_FRAME_TYPE = torch.arange(len(FRAME_TYPES))
for _a, _b in _MIRROR_PAIRS:
    MIRRORED_FRAME_TYPE[FRAME_TYPES.index(_a)] = FRAME_TYPES.index(_b)
    MIRRORED_FRAME_TYPE[FRAME_TYPES.index(_b)] = FRAME_TYPES.index(_a)


def mirror_beams(values: torch.Tensor) -> torch.Tensor:
    """Angle-indexed values (last axis) as seen in the mirror: ``out[..., i] = values[..., -i]``."""
    n = values.shape[-1]
    return values[..., (-torch.arange(n)) % n]


def mirror_bearing_rad(bearing_rad: torch.Tensor) -> torch.Tensor:
    """``-bearing``, kept in (-pi, pi] (a bearing of pi stays pi)."""
    mirrored = -bearing_rad
    return torch.where(mirrored <= -math.pi, mirrored + 2 * math.pi, mirrored)


def mirror_columns(columns: dict[str, torch.Tensor], num_waypoints: int | None) -> dict[str, torch.Tensor]:
    """The mirror image of every row of ``columns``.

    ``num_waypoints``: the waypoint classes ``L`` of a decision-rate ``action`` column (int
    classes); ``None`` for a control-rate ``action`` of ``(v, omega)`` rows. A column this module
    does not know how to reflect is a :class:`TrainingDataError` (mirroring it unchanged could
    be silently wrong).
    """
    out: dict[str, torch.Tensor] = {}
    for key, values in columns.items():
        if key in BEAM_INDEXED:
            out[key] = mirror_beams(values)
        elif key in UNCHANGED:
            out[key] = values.clone()
        elif key == FRAME_TYPE:
            out[key] = MIRRORED_FRAME_TYPE[values]
        elif key == OBS_GOAL:
            goal = values.clone()
            goal[:, 0] = mirror_bearing_rad(values[:, 0])
            out[key] = goal
        elif key == ACTION and num_waypoints is not None:
            if values.dtype.is_floating_point:
                raise TrainingDataError("mirror: waypoint classes expected in 'action', got floats")
            out[key] = (num_waypoints - 1) - values
        elif key == ACTION:
            if values.ndim != 2 or values.shape[1] != 2:
                shape = tuple(values.shape)
                raise TrainingDataError(f"mirror: (v, omega) rows expected in 'action', got {shape}")
            command = values.clone()
            command[:, 1] = -values[:, 1]
            out[key] = command
        else:
            raise TrainingDataError(f"mirror: no reflection known for column {key!r}")
    return out


def with_mirror_images(table: FrameTable, num_waypoints: int | None) -> FrameTable:
    """``table`` followed by the mirror image of each of its episodes (as new episodes: ids
    after the largest one, so stacks and episode-level splits never mix a row with its image)."""
    if len(table) == 0:
        return table
    mirrored = mirror_columns(table.columns, num_waypoints)
    columns = {k: torch.cat([v, mirrored[k]]) for k, v in table.columns.items()}
    offset = int(table.episode_ids.max()) + 1
    demo_ids = None
    if table.demo_ids is not None:  # an image is a demonstration of its own
        demo_ids = torch.cat([table.demo_ids, table.demo_ids + int(table.demo_ids.max()) + 1])
    return FrameTable(columns, torch.cat([table.episode_ids, table.episode_ids + offset]), demo_ids)
