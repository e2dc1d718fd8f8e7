"""``bcnav dataset list / info / validate / export`` and the offline push refusal (cli/dataset.py)."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from data_factories import make_dataset
from typer.testing import CliRunner

from bcnav_pipeline.cli.dataset import app
from bcnav_pipeline.constants import OBS_LIDAR
from bcnav_pipeline.data import dataset_content_hash, load_lerobot, validate_dataset

GIT_SHA = "abc123" + "0" * 34


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("project")
    provenance = {"stage": "generate_planner_demos", "git_sha": GIT_SHA, "params": {"generate": {"seed": 3}}}
    make_dataset(
        root / "datasets/simple/planner_raw", "raw", num_episodes=3, num_frames=4, provenance=provenance
    )
    make_dataset(
        root / "datasets/simple/human_train",
        "train",
        num_episodes=4,
        num_frames=2,
        sources=("scripted", "teleop"),
        provenance={"stage": "augment", "git_sha": GIT_SHA},
    )
    return root


def run(*args: str):
    return CliRunner().invoke(app, list(args))


def tree_digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def test_list_shows_every_dataset_with_counts_sources_and_size(project):
    result = run("list", "--root", str(project))
    assert result.exit_code == 0, result.output
    lines = result.output.splitlines()
    assert lines[0].split() == ["dataset", "episodes", "frames", "fps", "sources", "size", "path"]
    human = next(line for line in lines if line.startswith("simple/human_train"))
    assert human.split()[1:5] == ["4", "14", "10", "scripted:2,"]
    assert "teleop:2" in human and "KiB" in human and human.endswith("datasets/simple/human_train")
    planner = next(line for line in lines if line.startswith("simple/planner_raw"))
    assert planner.split()[1:5] == ["3", "15", "10", "planner:3"]
    assert lines[-1].startswith("2 datasets under")

    rows = json.loads(run("list", "--root", str(project), "--json").output)
    assert [r["name"] for r in rows] == ["simple/human_train", "simple/planner_raw"]
    assert rows[0]["sources"] == {"scripted": 2, "teleop": 2} and rows[0]["size_bytes"] > 0


def test_list_reads_bcnav_root_and_reports_an_empty_project(tmp_path, monkeypatch):
    monkeypatch.setenv("BCNAV_ROOT", str(tmp_path))
    result = run("list")
    assert result.exit_code == 0
    assert f"no datasets under {tmp_path / 'datasets'}" in result.output


def test_info_shows_features_units_stats_sources_and_provenance(project):
    result = run("info", "simple/planner_raw", "--root", str(project))
    assert result.exit_code == 0, result.output
    out = result.output
    assert "LeRobot v3.0, 10 Hz, 3 episodes, 15 frames" in out
    assert "sources   planner:3" in out
    assert "observation.lidar" in out and "(72,)" in out and "ranges [m]" in out
    assert "observation.state" in out and "x [m], y [m], yaw [rad]" in out
    assert "min=" in out and "mean=" in out
    assert f"git sha     {GIT_SHA}" in out and "stage       generate_planner_demos" in out

    summary = json.loads(run("info", "simple/human_train", "--root", str(project), "--json").output)
    assert summary["sources"] == {"scripted": 2, "teleop": 2}
    assert summary["features"]["observation.lidar_stack"]["shape"] == [2, 72]
    assert summary["stats"]["observation.lidar_stack"]["min"] >= 0.0
    assert summary["provenance"]["provenance"]["stage"] == "augment"


def test_info_of_an_unknown_dataset_exits_2_and_lists_the_known_ones(project):
    result = run("info", "simple/nope", "--root", str(project))
    assert result.exit_code == 2
    assert "no dataset 'simple/nope'" in result.output
    assert "simple/human_train, simple/planner_raw" in result.output


def test_validate_accepts_a_good_dataset(project):
    result = run("validate", str(project / "datasets/simple/planner_raw"))
    assert result.exit_code == 0, result.output
    assert result.output.strip().endswith(": valid")


def _corrupt(root: Path) -> None:
    """Shift one timestamp, break a frame_index, change a lidar value, drop a metadata field."""
    data_file = next((root / "data").rglob("*.parquet"))
    table = pq.read_table(data_file)
    timestamps = table.column("timestamp").to_numpy().copy()
    timestamps[2] += 0.05
    frame_index = table.column("frame_index").to_numpy().copy()
    frame_index[6] = 9
    lidar = table.column(OBS_LIDAR).combine_chunks()
    values = lidar.flatten().to_numpy().copy()
    values[0] = 1000.0
    table = table.set_column(
        table.schema.get_field_index("timestamp"), "timestamp", pa.array(timestamps, pa.float32())
    )
    table = table.set_column(
        table.schema.get_field_index("frame_index"), "frame_index", pa.array(frame_index)
    )
    table = table.set_column(
        table.schema.get_field_index(OBS_LIDAR),
        OBS_LIDAR,
        pa.FixedSizeListArray.from_arrays(pa.array(values), 72),
    )
    pq.write_table(table, data_file)
    episodes_file = next((root / "meta" / "episodes").rglob("*.parquet"))
    meta = pq.read_table(episodes_file)
    sources = meta.column("bcnav/source").to_pylist()
    sources[1] = None
    meta = meta.set_column(
        meta.schema.get_field_index("bcnav/source"), "bcnav/source", pa.array(sources, pa.string())
    )
    pq.write_table(meta, episodes_file)


def test_validate_lists_every_reason_and_exits_2(tmp_path):
    root = make_dataset(tmp_path / "ds", "raw", num_episodes=2, num_frames=4)
    _corrupt(root)
    result = run("validate", str(root), "--no-load")
    assert result.exit_code == 2
    out = result.output
    assert "INVALID" in out
    assert "episode 0: timestamp at frame 2 is off frame_index/fps by 0.05 s" in out
    assert "episode 1: frame_index is not contiguous 0..4" in out
    assert "episode 1: metadata 'source' is None" in out
    assert (
        "stats['observation.lidar']: stored max, mean, " in out
        and "differ from recomputed (max |diff| 991)" in out
    )
    assert "stats['frame_index']: stored max," in out
    assert len(validate_dataset(root, load_check=False)) == len(
        [line for line in out.splitlines() if line.startswith("  - ")]
    )


@pytest.mark.parametrize("part", ["data", "meta/episodes", "meta/tasks.parquet"])
def test_validate_names_a_truncated_parquet_file(tmp_path, part):
    root = make_dataset(tmp_path / "ds", "raw", num_episodes=2, num_frames=4)
    broken = root / part if part.endswith(".parquet") else next((root / part).rglob("*.parquet"))
    broken.write_bytes(broken.read_bytes()[:100])
    problems = validate_dataset(root, load_check=False)
    unreadable = [p for p in problems if "not a readable Parquet file" in p]
    assert len(unreadable) == 1
    assert broken.relative_to(root).as_posix() in unreadable[0]
    result = run("validate", str(root), "--no-load")
    assert result.exit_code == 2
    assert unreadable[0] in result.output


def test_validate_rejects_a_folder_that_is_not_a_dataset(tmp_path):
    result = run("validate", str(tmp_path))
    assert result.exit_code == 2
    assert "not a LeRobot dataset" in result.output


def test_export_writes_a_hub_format_copy_that_lerobot_loads(project, tmp_path):
    before = tree_digest(project / "datasets/simple/planner_raw")
    out = tmp_path / "export"
    result = run("export", "simple/planner_raw", str(out), "--root", str(project), "--repo-id", "me/planner")
    assert result.exit_code == 0, result.output
    assert (out / "README.md").is_file() and (out / "meta" / "info.json").is_file()
    assert sorted(p.name for p in out.iterdir()) == ["README.md", "data", "meta"]
    card = (out / "README.md").read_text()
    assert card.startswith("---\n") and "LeRobot" in card and "task_categories" in card
    assert "### How it was made" in card and f"`{GIT_SHA}`" in card
    assert "planner (3 episodes)" in card and "simple_train" in card
    assert "| `observation.lidar` | float32 | (72,) |" in card
    assert "seed: 3" in card  # params block

    from lerobot.datasets import LeRobotDataset

    loaded = LeRobotDataset("me/planner", root=out, video_backend="pyav")
    assert len(loaded) == 15 and loaded.num_episodes == 3
    assert dataset_content_hash(out) == dataset_content_hash(project / "datasets/simple/planner_raw")
    assert tree_digest(project / "datasets/simple/planner_raw") == before


def test_export_refuses_a_non_empty_folder(project, tmp_path):
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "x").write_text("x")
    result = run("export", "simple/planner_raw", str(tmp_path / "busy"), "--root", str(project))
    assert result.exit_code == 2
    assert "exists and is not empty" in result.output
    assert (tmp_path / "busy" / "x").read_text() == "x"


def test_push_offline_fails_clearly_and_changes_nothing(project):
    before = tree_digest(project)
    result = run("push", "simple/planner_raw", "--repo-id", "me/planner", "--root", str(project))
    assert result.exit_code == 2
    assert "offline: HF_HUB_OFFLINE is set" in result.output and "Nothing was changed" in result.output
    assert tree_digest(project) == before


def test_push_rejects_a_malformed_repo_id(project):
    result = run("push", "simple/planner_raw", "--repo-id", "no-slash", "--root", str(project))
    assert result.exit_code == 2
    assert "must look like user/name" in result.output


def test_loaded_lerobot_matches_values(project):
    dataset = load_lerobot(project / "datasets/simple/planner_raw")
    assert np.isfinite(dataset[0][OBS_LIDAR].numpy()).all()


def test_info_falls_back_to_the_producing_stages_run_json(tmp_path):
    root = tmp_path / "project"
    make_dataset(
        root / "datasets/urban/planner_raw",
        "raw",
        num_episodes=1,
        num_frames=2,
        provenance={"suite": "urban"},
    )
    run_file = root / "stages" / "generate_planner_demos" / "run.json"
    run_file.parent.mkdir(parents=True)
    run_json = {
        "stage": "generate_planner_demos",
        "git_sha": "1234567" + "0" * 33,
        "git_dirty": True,
        "params": {"generate": {"episodes_per_suite": 2}},
        "outputs": ["datasets/simple/planner_raw", "datasets/urban/planner_raw"],
    }
    run_file.write_text(json.dumps(run_json))
    result = run("info", "urban/planner_raw", "--root", str(root))
    assert result.exit_code == 0, result.output
    assert "stage       generate_planner_demos" in result.output
    assert "git sha     1234567" in result.output

    from bcnav_pipeline.data.card import card_description
    from bcnav_pipeline.data.catalog import describe

    card = card_description(describe(root / "datasets/urban/planner_raw", root))
    assert "`1234567" in card and "(uncommitted changes)" in card and "episodes_per_suite: 2" in card
    assert "| `action` | float32 | (2,) | commanded v [m/s], omega [rad/s] |" in card
