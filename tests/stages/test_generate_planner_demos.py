"""Stage generate_planner_demos on the real simulator with a tiny budget: files, metadata,
LeRobot loading, stats, dropped episodes, and byte-identical output for 1 and 2 workers."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pybullet")
pytest.importorskip("lerobot")

from bcnav_pipeline.config import Params, SuiteParams
from bcnav_pipeline.constants import ACTION, OBS_LIDAR, OBS_STATE, WAYPOINT_CLASS
from bcnav_pipeline.data.reader import load_lerobot, read_episodes, read_provenance
from bcnav_pipeline.data.stats import check_stats
from bcnav_pipeline.demos import planner as planner_demos
from bcnav_pipeline.pipeline import Project, Registry, run_stage
from bcnav_pipeline.stages import generate_planner_demos as stage

SUITE = "simple"


def make_project(root: Path, episodes: int, workers: int) -> Project:
    params = Params(suites={SUITE: SuiteParams(train_world="simple_train",
                                               test_world="simple_test")})
    params.generate.episodes_per_suite = episodes
    params.generate.workers = workers
    params.generate.seed = 3
    return Project(root=root, params=params, registry=Registry([stage.STAGE]))


def dataset_dir(root: Path) -> Path:
    return root / "datasets" / SUITE / "planner_raw"


def run_json(root: Path) -> dict:
    return json.loads((root / "stages" / stage.NAME / "run.json").read_text())


def test_stage_writes_a_loadable_planner_dataset(tmp_path):
    project = make_project(tmp_path, episodes=3, workers=1)
    run_stage(project, stage.NAME)
    root = dataset_dir(tmp_path)
    records = run_json(tmp_path)["records"]
    assert records["simple.episodes_requested"] == 3
    kept = records["simple.episodes_kept"]
    assert kept + records["simple.episodes_dropped"] == 3 and kept >= 2

    episodes = read_episodes(root)
    assert len(episodes) == kept
    for ep in episodes:
        meta = ep.metadata
        assert meta.world == "simple_train" and meta.source == "planner"
        assert meta.task_id is None and meta.seed in (3, 4, 5)
        assert math.dist(meta.start[:2], meta.goal) >= project.params.generate.min_start_goal_distance_m
        frames = ep.frames
        n = ep.num_frames
        np.testing.assert_allclose(frames[OBS_STATE][0], meta.start, atol=1e-5)
        assert frames[OBS_LIDAR].shape == (n, 72) and frames[ACTION].shape == (n, 2)
        dec = meta.extra["decision_frames"]
        assert dec[0] == 0 and all(b > a for a, b in itertools.pairwise(dec)) and dec[-1] < n
        assert meta.extra["num_decisions"] == len(dec)
        assert set(np.unique(frames[WAYPOINT_CLASS])) <= set(range(9))
        # the last frame is within one control step of the goal tolerance
        last = frames[OBS_STATE][-1]
        assert math.dist(last[:2], meta.goal) <= project.params.nav.goal_tolerance_m + 0.15

    ds = load_lerobot(root)
    assert ds.num_episodes == kept
    assert ds.num_frames == sum(ep.num_frames for ep in episodes)
    assert ds.fps == 10
    item = ds[0]
    assert tuple(item[OBS_LIDAR].shape) == (72,)
    assert check_stats(root) == []
    made_by = read_provenance(root)["provenance"]
    assert made_by["stage"] == stage.NAME and made_by["seed"] == 3
    assert made_by["params"] == project.params.slice(stage.STAGE.params) and "git_sha" not in made_by


def test_one_seed_gives_identical_data_for_one_and_two_workers(tmp_path):
    roots = []
    for workers in (1, 2):
        root = tmp_path / f"w{workers}"
        run_stage(make_project(root, episodes=2, workers=workers), stage.NAME)
        roots.append(dataset_dir(root))
    a, b = roots
    files = sorted(p.relative_to(a) for p in a.rglob("*.parquet"))
    assert files and files == sorted(p.relative_to(b) for p in b.rglob("*.parquet"))
    for rel in files:
        assert (a / rel).read_bytes() == (b / rel).read_bytes(), rel
    for rel in ("meta/info.json", "meta/stats.json"):
        assert json.loads((a / rel).read_text()) == json.loads((b / rel).read_text())


def test_failed_episodes_are_dropped_and_counted(tmp_path, monkeypatch):
    real = planner_demos.run_demo_job

    def failing_second(job):
        outcome = real(job)
        if job.episode_index == 1:
            return dataclasses.replace(outcome, result=None, failure="collision")
        return outcome

    monkeypatch.setattr(stage, "run_demo_job", failing_second)
    run_stage(make_project(tmp_path, episodes=3, workers=1), stage.NAME)
    records = run_json(tmp_path)["records"]
    assert records["simple.dropped"].get("collision", 0) >= 1
    assert 4 in records["simple.dropped_seeds"]
    seeds = [ep.metadata.seed for ep in read_episodes(dataset_dir(tmp_path))]
    assert 4 not in seeds and seeds == sorted(seeds)
    assert len(seeds) == records["simple.episodes_kept"]


def test_every_suite_gets_its_own_dataset_from_one_pool(tmp_path):
    params = Params(suites={
        "a": SuiteParams(train_world="simple_train", test_world="simple_test"),
        "b": SuiteParams(train_world="simple_test", test_world="simple_train"),
    })
    params.generate.episodes_per_suite = 2
    params.generate.workers = 2
    run_stage(Project(root=tmp_path, params=params, registry=Registry([stage.STAGE])),
              stage.NAME)
    records = run_json(tmp_path)["records"]
    for suite, world in (("a", "simple_train"), ("b", "simple_test")):
        episodes = read_episodes(tmp_path / "datasets" / suite / "planner_raw")
        assert {ep.metadata.world for ep in episodes} == {world}
        assert [ep.metadata.seed for ep in episodes] == [0, 1][: len(episodes)]
        assert records[f"{suite}.episodes_requested"] == 2
        assert records[f"{suite}.world"] == world
