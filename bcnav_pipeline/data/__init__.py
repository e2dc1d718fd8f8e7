"""The dataset layer every stage writes through: LeRobot v3.0 datasets via the real ``lerobot``.

Public API::

    raw_features(num_beams=72)                       control-rate episodes
    decision_features(num_beams=72)                  one frame per 2 m decision
    train_features(stack_size=2, bearing_bins=20)    stacked training samples
    Episode(frames, metadata, task=None)             frames[key]: (T, *shape) arrays
    EpisodeMetadata(world, task_id, start, goal, seed, source, extra={})
    write_dataset(root, repo_id, fps, features, episodes, provenance=None) -> DatasetSummary
                                                     (UntestedLeRobotError on an untested lerobot)
    read_episodes(root, episodes=None, keys=None) -> list[Episode]
    read_episode_records(root) -> list[EpisodeRecord]      metadata only, no frames
    read_features(root) / read_info(root) / read_provenance(root)
    load_lerobot(root, repo_id=None, **kwargs) -> LeRobotDataset   offline, root= always
    recompute_stats(root, write=False) / check_stats(root) -> list[str]
    dataset_content_hash(root) -> str
    validate_dataset(root) -> list[str]
    stage_provenance(ctx, **facts) -> dict             provenance= for write_dataset in a stage

Importing this package does not import torch or lerobot; the functions that need them import
them when called.
"""

from .episode import Episode, EpisodeMetadata, check_episode, task_string
from .features import FEATURE_UNITS, decision_features, raw_features, train_features
from .hashing import dataset_content_hash
from .provenance import stage_provenance
from .reader import (
    EpisodeRecord,
    load_lerobot,
    read_episode_records,
    read_episodes,
    read_features,
    read_info,
    read_provenance,
)
from .stats import check_stats, recompute_stats
from .validate import validate_dataset
from .writer import DatasetSummary, UntestedLeRobotError, write_dataset

__all__ = [
    "FEATURE_UNITS",
    "DatasetSummary",
    "Episode",
    "EpisodeMetadata",
    "EpisodeRecord",
    "UntestedLeRobotError",
    "check_episode",
    "check_stats",
    "dataset_content_hash",
    "decision_features",
    "load_lerobot",
    "raw_features",
    "read_episode_records",
    "read_episodes",
    "read_features",
    "read_info",
    "read_provenance",
    "recompute_stats",
    "stage_provenance",
    "task_string",
    "train_features",
    "validate_dataset",
    "write_dataset",
]
