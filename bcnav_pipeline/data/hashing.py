"""A content hash of a dataset that ignores when and where it was written.

It covers the frame rate, the feature spec, the task texts, the per-episode table (lengths,
frame ranges, bcnav metadata) and the values of every frame column, in order. It leaves out
file layout, parquet writer details, ``meta/bcnav.json`` (provenance, wall-clock times) and
``meta/stats.json`` (derived from the frames).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from .reader import column_to_numpy, read_episode_records, read_features, read_frame_table, read_info


def dataset_content_hash(root: Path) -> str:
    """Hex SHA-256 of the data content at ``root`` (same data -> same hash)."""
    root = Path(root)
    info = read_info(root)
    features = read_features(root, include_defaults=True)
    digest = hashlib.sha256()

    def feed(obj: object) -> None:
        digest.update(json.dumps(obj, sort_keys=True, separators=(",", ":")).encode())
        digest.update(b"\0")

    feed(
        {
            "codebase_version": info.get("codebase_version"),
            "fps": info.get("fps"),
            "features": {
                k: {"dtype": v["dtype"], "shape": list(v["shape"]), "names": v.get("names")}
                for k, v in features.items()
            },
        }
    )
    for record in read_episode_records(root):
        feed(
            {
                "episode_index": record.episode_index,
                "length": record.length,
                "from": record.dataset_from_index,
                "to": record.dataset_to_index,
                "tasks": list(record.tasks),
                "metadata": None if record.metadata is None else record.metadata.to_dict(),
            }
        )
    table = read_frame_table(root)
    for key in sorted(features):
        if key not in table.column_names:
            feed({"missing_column": key})
            continue
        values = np.ascontiguousarray(column_to_numpy(table.column(key), features[key]["shape"]))
        feed({"column": key, "dtype": str(values.dtype), "shape": list(values.shape)})
        digest.update(values.tobytes())
    return digest.hexdigest()
