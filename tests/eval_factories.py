"""Factories for evaluation/report tests: world files, a human-demo dataset, a report project.

Usage::

    from eval_factories import make_report_project
    root = make_report_project(tmp_path, monkeypatch)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import yaml
from data_factories import make_frames

from bcnav_pipeline.constants import OBS_STATE
from bcnav_pipeline.data import Episode, EpisodeMetadata, raw_features, write_dataset
from bcnav_pipeline.evaluation.synthetic import synthetic_trials
from bcnav_pipeline.worlds import World

SUITE = "synthetic"


def write_world_files(folder: Path, worlds: list[World]) -> Path:
    """World YAML files (``<name>.yaml``) in ``folder`` for ``BCNAV_WORLDS_PATH``."""
    folder.mkdir(parents=True, exist_ok=True)
    for world in worlds:
        (folder / f"{world.name}.yaml").write_text(
            yaml.safe_dump(world.model_dump(mode="json"), sort_keys=False))
    return folder


def write_demo_dataset(root: Path, demos: dict[tuple[str, str], list[np.ndarray]]) -> Path:
    """A raw LeRobot dataset whose episodes' ``observation.state`` follows ``demos``."""
    features = raw_features(num_beams=72)
    episodes = []
    for i, ((world, task_id), paths) in enumerate(sorted(demos.items())):
        for j, xy in enumerate(paths):
            frames = make_frames(features, len(xy), seed=10 * i + j)
            state = np.zeros((len(xy), 3), dtype=np.float32)
            state[:, :2] = xy
            frames[OBS_STATE] = state
            meta = EpisodeMetadata(world=world, task_id=task_id,
                                   start=(float(xy[0, 0]), float(xy[0, 1]), 0.0),
                                   goal=(float(xy[-1, 0]), float(xy[-1, 1])), seed=j,
                                   source="scripted")
            episodes.append(Episode(frames=frames, metadata=meta))
    write_dataset(root, "bcnav/test_human_eval_raw", 10, features, episodes,
                  provenance={"stage": "ingest_human_demos"})
    return root


def make_report_project(tmp_path: Path, monkeypatch, trials_per_task: int = 3) -> Path:
    """A project root with one synthetic suite: params.yaml, world files, the trials table
    and the held-out human demos, ready for the ``report`` stage."""
    root = tmp_path / "project"
    trials, worlds, demos = synthetic_trials(suite=SUITE, trials_per_task=trials_per_task)
    write_world_files(tmp_path / "worlds", [w for _, w in worlds.values()])
    monkeypatch.setenv("BCNAV_WORLDS_PATH", str(tmp_path / "worlds"))
    monkeypatch.delenv("BCNAV_PARAMS", raising=False)
    monkeypatch.delenv("BCNAV_ROOT", raising=False)
    (root / "stages" / "evaluate" / SUITE).mkdir(parents=True)
    trials.to_parquet(root / "stages" / "evaluate" / SUITE / "trials.parquet")
    write_demo_dataset(root / "datasets" / SUITE / "human_eval_raw", demos)
    params = {
        "suites": {SUITE: {"train_world": worlds["train"][0], "test_world": worlds["test"][0]}},
        "evaluate": {"trials_per_task": trials_per_task},
        "report": {"bootstrap_samples": 100},
    }
    (root / "params.yaml").write_text(yaml.safe_dump(params))
    return root


def make_checkpoint(directory: Path, method: str, seed: int = 0) -> Path:
    """An untrained but loadable checkpoint of ``method`` (stats from synthetic data)."""
    import torch

    from bcnav_pipeline.policies import compute_stats, default_config, get_method, make_policy
    from bcnav_pipeline.training.checkpoint import save_checkpoint
    from bcnav_pipeline.training.data import table_from_frames
    from bcnav_pipeline.training.runner import prepare_table
    from bcnav_pipeline.training.synthetic import control_episodes, decision_episodes

    config = default_config(method)
    if get_method(method).data_rate == "decision":
        frames = decision_episodes(2, 4, seed=seed)
    else:
        frames = control_episodes(2, 8, seed=seed)
    table = prepare_table(method, config, table_from_frames(frames))
    torch.manual_seed(seed)
    policy = make_policy(method, config, compute_stats(method, config, table.columns))
    return save_checkpoint(directory, policy, epochs_done=0)


def eval_task_demos(world_names: list[str], n: int = 2) -> dict[tuple[str, str], list]:
    """Straight-line 'human' demos (start -> goal, slightly offset) for every eval task."""
    from bcnav_pipeline.worlds import load_world

    demos = {}
    for name in world_names:
        world = load_world(name)
        for task_id, task in world.tasks_of_kind("eval").items():
            s, g = np.array(task.start_xy_m), np.array(task.goal_xy_m)
            line = s + np.linspace(0.0, 1.0, 30)[:, None] * (g - s)
            demos[(name, task_id)] = [line + 0.05 * k for k in range(n)]
    return demos
