"""The whole pipeline on the smoke profile, twice from a clean state: once with
`bcnav stage run all`, once with a real `dvc repro`. Both must produce identical
reports/metrics.json and identical dataset contents; a second `dvc repro` runs nothing."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from bcnav_pipeline.config import load_params

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(shutil.which("dvc", path=str(BIN)) is None, reason="dvc (test extra) not installed"),
]


def _env(root: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("BCNAV_")}
    env.update(
        CI="true",
        HF_HUB_OFFLINE="1",
        DVC_NO_ANALYTICS="1",
        DVC_SITE_CACHE_DIR=str(root / ".dvc-site"),
        PATH=f"{BIN}{os.pathsep}{env['PATH']}",
    )
    return env


def _project(root: Path, merged_params: bool) -> Path:
    root.mkdir(parents=True)
    if merged_params:  # DVC reads params.yaml only, so it holds the merged smoke values
        params = load_params([REPO / "params.yaml", REPO / "params" / "smoke.yaml"])
        (root / "params.yaml").write_text(yaml.safe_dump(params.model_dump(mode="json"), sort_keys=False))
    else:
        shutil.copy(REPO / "params.yaml", root / "params.yaml")
        shutil.copytree(REPO / "params", root / "params")
    shutil.copy(REPO / "dvc.yaml", root / "dvc.yaml")
    # dvc.yaml names the package sources as code dependencies, relative to the root.
    shutil.copytree(REPO / "bcnav_pipeline", root / "bcnav_pipeline", ignore=shutil.ignore_patterns("__pycache__"))
    return root


def _dataset_hashes(root: Path) -> dict[str, str]:
    from bcnav_pipeline.data import dataset_content_hash

    return {
        str(info.parent.parent.relative_to(root)): dataset_content_hash(info.parent.parent)
        for info in sorted((root / "datasets").glob("*/*/meta/info.json"))
    }


def test_smoke_pipeline_cli_and_dvc_are_identical(tmp_path):
    cli_root = _project(tmp_path / "cli", merged_params=False)
    dvc_root = _project(tmp_path / "dvc", merged_params=True)
    dvc = lambda *a: subprocess.run(["dvc", *a], cwd=dvc_root, env=_env(dvc_root), capture_output=True, text=True, timeout=1200)
    assert dvc("init", "--no-scm").returncode == 0
    dvc("config", "core.analytics", "false")
    dvc("config", "core.check_update", "false")

    cli = subprocess.Popen(
        [str(BIN / "bcnav"), "stage", "run", "all", "--params", "params/smoke.yaml"],
        cwd=cli_root, env=_env(cli_root), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )
    repro = dvc("repro")
    cli_out, cli_err = cli.communicate(timeout=1200)
    assert cli.returncode == 0, cli_err[-3000:]
    assert repro.returncode == 0, (repro.stdout + repro.stderr)[-3000:]
    assert f"Report: {cli_root / 'reports' / 'index.html'}" in cli_out

    for root in (cli_root, dvc_root):
        assert (root / "reports" / "index.html").stat().st_size > 10_000
        for stage in ("generate_planner_demos", "ingest_human_demos", "segment", "augment", "pretrain", "finetune", "evaluate", "report"):
            assert json.loads((root / "stages" / stage / "run.json").read_text())["status"] == "succeeded"
    assert (cli_root / "reports" / "metrics.json").read_bytes() == (dvc_root / "reports" / "metrics.json").read_bytes()
    cli_hashes, dvc_hashes = _dataset_hashes(cli_root), _dataset_hashes(dvc_root)
    assert set(cli_hashes) >= {f"datasets/{s}/{d}" for s in ("simple", "urban") for d in ("planner_raw", "human_raw", "human_eval_raw", "planner_train", "human_train", "eval_rollouts")}
    assert cli_hashes == dvc_hashes

    again = dvc("repro")
    assert again.returncode == 0 and "Running stage" not in again.stdout
    status = subprocess.run([str(BIN / "bcnav"), "stage", "status", "--params", "params/smoke.yaml"], cwd=cli_root, env=_env(cli_root), capture_output=True, text=True)
    assert status.stdout.count("up to date") == 8, status.stdout
