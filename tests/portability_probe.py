"""Run the pretrain and evaluate stages of a tiny project in this (fresh) process; print JSON.

``python tests/portability_probe.py ROOT`` prints ``{"weights": {run folder: sha256 of its
weights, by name}, "trials": sha256 of trials.parquet, "rollouts": content hash of the
eval_rollouts dataset, "platform": portability.describe()}``. ``tests/test_portability.py``
runs it under different forced CPU dispatch levels.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import bcnav_pipeline  # noqa: F401 - first, as the bcnav entry point does: pins the dispatch
from safetensors.torch import load_file
from bcnav_pipeline import portability
from bcnav_pipeline.data import dataset_content_hash
from bcnav_pipeline.pipeline import Registry, run_stage
from bcnav_pipeline.project import open_project
from bcnav_pipeline.stages import evaluate, pretrain
from bcnav_pipeline.training.checkpoint import MODEL_FILE


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _weights_sha256(path: Path) -> str:
    digest = hashlib.sha256()
    for name, tensor in sorted(load_file(str(path)).items()):
        digest.update(name.encode())
        digest.update(tensor.numpy().tobytes())
    return digest.hexdigest()


def main(root: Path) -> None:
    project = open_project(root, registry=Registry([pretrain.STAGE, evaluate.STAGE]))
    run_stage(project, "pretrain")
    run_stage(project, "evaluate")
    weights = {str(p.parent.relative_to(root)): _weights_sha256(p)
               for p in sorted((root / "stages/pretrain").rglob(MODEL_FILE))}
    print(json.dumps({
        "weights": weights,
        "trials": _sha256(root / "stages/evaluate/simple/trials.parquet"),
        "rollouts": dataset_content_hash(root / "datasets/simple/eval_rollouts"),
        "platform": portability.describe(),
    }))


if __name__ == "__main__":
    main(Path(sys.argv[1]))
