"""Factories for evaluation/report tests: synthetic worlds, human demonstrations and trials
tables, world files, a human-demo dataset, a report project, untrained checkpoints.

The synthetic trials simulate nothing: trajectories are the average demonstration plus smooth
seeded noise whose size depends on the method, and outcomes are seeded coin flips.
Deterministic for a given ``seed``.

Usage::

    from eval_factories import make_report_project, synthetic_trials
    root = make_report_project(tmp_path, monkeypatch)
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml
from data_factories import make_frames

from bcnav_pipeline.constants import OBS_STATE
from bcnav_pipeline.data import Episode, EpisodeMetadata, raw_features, write_dataset
from bcnav_pipeline.evaluation import clearance
from bcnav_pipeline.evaluation.methods import (
    ALL_METHODS,
    BC_HUMAN_ONLY,
    BC_MASKED,
    BC_PRETRAIN_ONLY,
    BOJARSKI,
    PFEIFFER,
    PLANNER,
    PROPOSED,
)
from bcnav_pipeline.evaluation.metrics import average_demonstration, trajectory_inverse_mhd
from bcnav_pipeline.evaluation.plan import UNTRAINED_SEED
from bcnav_pipeline.evaluation.trials import TrialRecord, trials_frame
from bcnav_pipeline.worlds import Obstacle, SpawnRegion, Task, World

SUITE = "synthetic"

# (success probability, lateral noise [m]) per method.
_PROFILE = {
    PROPOSED: (0.95, 0.15),
    BOJARSKI: (0.35, 1.2),
    PFEIFFER: (0.6, 0.8),
    PLANNER: (1.0, 0.9),
    BC_PRETRAIN_ONLY: (0.9, 0.8),
    BC_HUMAN_ONLY: (0.5, 0.4),
    BC_MASKED: (0.98, 0.15),
}


def synthetic_world(name: str = "synthetic_train", size_xy_m: tuple[float, float] = (12.0, 10.0)
                    ) -> World:
    """A walled rectangle with a target-labelled box in the middle and two eval tasks."""
    w, h = size_xy_m
    t = 0.2
    walls = [
        Obstacle(name="wall_s", label="wall", center_xy_m=(w / 2, t / 2), size_xy_m=(w, t)),
        Obstacle(name="wall_n", label="wall", center_xy_m=(w / 2, h - t / 2), size_xy_m=(w, t)),
        Obstacle(name="wall_w", label="wall", center_xy_m=(t / 2, h / 2), size_xy_m=(t, h)),
        Obstacle(name="wall_e", label="wall", center_xy_m=(w - t / 2, h / 2), size_xy_m=(t, h)),
    ]
    box = Obstacle(name="blue_box", label="blue_box", center_xy_m=(w / 2, h / 2),
                   size_xy_m=(1.5, 1.5))
    barrier = Obstacle(name="barrier", label="barrier", shape="cylinder",
                       center_xy_m=(w * 0.25, h * 0.7), radius_m=0.4)
    tasks = {
        "eval_0": Task(kind="eval", start_xy_m=(1.5, h / 2), goal_xy_m=(w - 1.5, h / 2)),
        "eval_1": Task(kind="eval", start_xy_m=(1.5, 1.5), goal_xy_m=(w - 1.5, h - 1.5),
                       start_yaw_rad=math.pi / 4),
    }
    return World(name=name, size_xy_m=size_xy_m, obstacles=(*walls, box, barrier),
                 target_labels=("blue_box",), tasks=tasks,
                 spawn_regions=(SpawnRegion(min_xy_m=(1.0, 1.0), max_xy_m=(w - 1.0, h - 1.0)),))


def synthetic_demos(world: World, task_id: str, n: int = 4, seed: int = 0) -> list[np.ndarray]:
    """``n`` human-like demos of a task: an arc bulging 2.5 m away from the straight line,
    with seeded jitter, sampled at irregular spacing."""
    rng = np.random.default_rng(seed)
    task = world.tasks[task_id]
    start, goal = np.array(task.start_xy_m), np.array(task.goal_xy_m)
    direction = goal - start
    normal = np.array([-direction[1], direction[0]]) / np.linalg.norm(direction)
    demos = []
    for _ in range(n):
        s = np.sort(np.concatenate([[0.0, 1.0], rng.uniform(0, 1, 40)]))
        bulge = (2.5 + rng.normal(0, 0.2)) * np.sin(math.pi * s)
        demos.append(start + np.outer(s, direction) + np.outer(bulge, normal))
    return demos


def _rollout(reference: np.ndarray, noise_m: float, rng: np.random.Generator) -> np.ndarray:
    n = len(reference)
    s = np.linspace(0.0, 1.0, n)
    offsets = sum(rng.normal(0, noise_m) * np.sin(math.pi * k * s) for k in (1, 2))
    tangent = np.gradient(reference, axis=0)
    normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    return reference + offsets[:, None] * normal


def synthetic_trials(
    worlds: dict[str, tuple[str, World]] | None = None,
    *,
    suite: str = "synthetic",
    methods: tuple[str, ...] = ALL_METHODS,
    seeds: tuple[int, ...] = (0,),
    trials_per_task: int = 10,
    seed: int = 0,
):
    """A validated trials table. ``worlds``: role -> (world name, World); defaults to a train
    and a test synthetic world. Returns ``(trials, worlds, demos)`` with ``demos[(world,
    task_id)]`` the held-out human demonstrations."""
    if worlds is None:
        worlds = {"train": ("synthetic_train", synthetic_world("synthetic_train")),
                  "test": ("synthetic_test", synthetic_world("synthetic_test", (18.0, 14.0)))}
    rng = np.random.default_rng(seed)
    records: list[TrialRecord] = []
    demos: dict[tuple[str, str], list[np.ndarray]] = {}
    for role, (name, world) in worlds.items():
        for task_id in sorted(world.tasks_of_kind("eval")):
            task_demos = synthetic_demos(world, task_id, seed=int(rng.integers(1 << 31)))
            demos[(name, task_id)] = task_demos
            reference = average_demonstration(task_demos, n_points=100)
            passed = clearance.passed_groups(reference, clearance.target_groups(world, 0.67))
            for method in methods:
                p_success, noise_m = _PROFILE.get(method, (0.5, 1.0))
                for s in ((UNTRAINED_SEED,) if method == PLANNER else seeds):
                    for k in range(trials_per_task):
                        traj = _rollout(reference, noise_m, rng)
                        success = bool(rng.random() < p_success)
                        collided = not success and bool(rng.random() < 0.5)
                        if not success:
                            traj = traj[: max(2, int(len(traj) * rng.uniform(0.2, 0.9)))]
                        length = float(np.sum(np.linalg.norm(np.diff(traj, axis=0), axis=1)))
                        clear = clearance.path_clearance(world, traj)
                        n_passed, n_same = clearance.same_side_counts(traj, passed)
                        records.append(TrialRecord(
                            suite=suite, world=name, world_role=role, task_id=task_id,
                            method=method, seed=s, trial=k, success=success, collided=collided,
                            timed_out=not success and not collided,
                            decision_steps=math.ceil(length / 2.0),
                            path_length_m=length, time_s=length / 0.8,
                            min_target_clearance_m=clear.target_m,
                            min_other_clearance_m=clear.other_m,
                            targets_passed=n_passed, targets_same_side=n_same,
                            inv_mhd=trajectory_inverse_mhd(traj, reference) if success
                            else math.nan,
                            traj_x_m=traj[:, 0].tolist(), traj_y_m=traj[:, 1].tolist(),
                        ))
    return trials_frame(records), worlds, demos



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
    from bcnav_pipeline.benchmarks.synthetic_data import control_episodes, decision_episodes
    from bcnav_pipeline.training.run_one import prepare_table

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
