"""``bcnav dataset push`` with the real huggingface_hub client against a loopback fake hub.

The push and the reload run in subprocesses, because huggingface_hub reads ``HF_ENDPOINT``,
``HF_HUB_OFFLINE`` and ``HF_HOME`` when it is imported. The only stub is ``RepoCard.validate``,
which posts to a fixed public address; the endpoint-relative YAML check is served by the fake.
"""

from __future__ import annotations

import hashlib
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from data_factories import make_dataset
from fakehub import FakeHub

from bcnav_pipeline.data import dataset_content_hash

REPO_ROOT = Path(__file__).resolve().parents[2]
TOKEN = "hf_loopback_test_token"
GIT_SHA = "feedbeef" * 5

CLI_WITH_STUB = """
import sys
import huggingface_hub.repocard as repocard
repocard.RepoCard.validate = lambda self, repo_type=None: None  # fixed public address
from bcnav_pipeline.cli.dataset import app
sys.argv = ["bcnav dataset", *sys.argv[1:]]
app()
"""

RELOAD = """
import json, sys
from lerobot.datasets import LeRobotDataset
dataset = LeRobotDataset(sys.argv[1], root=sys.argv[2], video_backend="pyav", **json.loads(sys.argv[3]))
item = dataset[len(dataset) - 1]
print(json.dumps({"frames": len(dataset), "episodes": dataset.num_episodes,
                  "last_episode_index": int(item["episode_index"]), "task": item["task"]}))
"""


def tree_digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def hub_env(tmp_path: Path, hub: FakeHub, token: str | None) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("HF_", "HUGGING"))}
    env.update(
        {
            "HF_ENDPOINT": hub.url,
            "HF_HUB_OFFLINE": "0",
            "HF_HOME": str(tmp_path / "hf_home"),
            "HF_HUB_DISABLE_TELEMETRY": "1",
            "NO_PROXY": "127.0.0.1,localhost",
            "no_proxy": "127.0.0.1,localhost",
            "PYTHONPATH": os.pathsep.join([str(REPO_ROOT), env.get("PYTHONPATH", "")]),
        }
    )
    if token:
        env["HF_TOKEN"] = token
    return env


def run_cli(env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-c", CLI_WITH_STUB, *args],
        check=False,
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
    )


@pytest.fixture
def project(tmp_path) -> Path:
    root = tmp_path / "project"
    make_dataset(
        root / "datasets/simple/human_raw",
        "raw",
        num_episodes=3,
        num_frames=4,
        sources=("scripted", "teleop"),
        provenance={"stage": "ingest_human_demos", "git_sha": GIT_SHA, "params": {"ingest": {"seed": 5}}},
    )
    return root


@pytest.mark.slow
def test_push_to_a_loopback_hub_then_reload_as_lerobot_dataset(tmp_path, project):
    dataset_root = project / "datasets/simple/human_raw"
    before = tree_digest(project)
    with FakeHub(tokens={TOKEN}) as hub:
        env = hub_env(tmp_path, hub, TOKEN)
        result = run_cli(
            env,
            "push",
            "simple/human_raw",
            "--repo-id",
            "tester/bcnav-human",
            "--private",
            "--branch",
            "exp1",
            "--root",
            str(project),
        )
        assert result.returncode == 0, result.stderr[-3000:]
        assert f"pushed simple/human_raw to {hub.url}/datasets/tester/bcnav-human/tree/exp1" in result.stdout

        repo = hub.repos["tester/bcnav-human"]
        assert repo.private and repo.repo_type == "dataset"
        assert set(repo.branches) == {"main", "exp1"}
        assert repo.tags["v3.0"] == repo.branches["exp1"]
        files = hub.files("tester/bcnav-human", "exp1")
        assert {
            "README.md",
            "meta/info.json",
            "meta/stats.json",
            "meta/tasks.parquet",
            "meta/bcnav.json",
        } <= set(files)
        assert any(p.startswith("data/chunk-000/") for p in files)
        card = files["README.md"].decode()
        assert "### How it was made" in card and f"`{GIT_SHA}`" in card
        assert "scripted (2 episodes), teleop (1 episode)" in card
        assert "ingest_human_demos" in card and "seed: 5" in card
        assert "| `observation.lidar` | float32 | (72,) |" in card
        front = hub.validated_cards[-1]
        assert "LeRobot" in front["tags"] and "bcnav" in front["tags"] and front["license"] == "apache-2.0"

        reload_root = tmp_path / "reloaded"
        reload = subprocess.run(
            [sys.executable, "-c", RELOAD, "tester/bcnav-human", str(reload_root), json.dumps({})],
            check=False,
            env=env,
            capture_output=True,
            text=True,
            timeout=240,
        )
        assert reload.returncode == 0, reload.stderr[-3000:]
    loaded = json.loads(reload.stdout.strip().splitlines()[-1])
    assert loaded == {
        "frames": 15,
        "episodes": 3,
        "last_episode_index": 2,
        "task": "navigate to the goal of task t2 in simple_train",
    }
    assert dataset_content_hash(reload_root) == dataset_content_hash(dataset_root)
    assert tree_digest(project) == before  # pushing changed nothing locally


def test_push_without_a_token_fails_clearly_and_sends_nothing(tmp_path, project):
    before = tree_digest(project)
    with FakeHub(tokens={TOKEN}) as hub:
        result = run_cli(
            hub_env(tmp_path, hub, token=None),
            "push",
            "simple/human_raw",
            "--repo-id",
            "tester/x",
            "--root",
            str(project),
        )
        sent = [r for r in hub.requests if r[0] != "GET"]
    assert result.returncode == 2, result.stderr
    assert "no Hugging Face token: set HF_TOKEN or run `hf auth login`" in result.stderr
    assert "Nothing was changed" in result.stderr
    assert sent == [] and hub.repos == {}
    assert tree_digest(project) == before
