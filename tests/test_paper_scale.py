"""The paper-scale run (deselected by default; `pytest -m paper_scale`; the README gives its
measured time): `bcnav stage run all` on the default params (three training seeds) in a fresh
project, ending with the report; every world has 50 trials per task per seed of each trained
method and one set of planner trials, and the paper's floor on success holds."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent

pytestmark = pytest.mark.paper_scale


def test_default_params_run_ends_with_the_report(tmp_path):
    root = tmp_path / "paper"
    root.mkdir()
    shutil.copy(REPO / "params.yaml", root / "params.yaml")
    env = {k: v for k, v in os.environ.items() if not k.startswith("BCNAV_")}
    env.update(CI="true", HF_HUB_OFFLINE="1")
    out = subprocess.run([str(BIN / "bcnav"), "stage", "run", "all"], cwd=root, env=env,
                         capture_output=True, text=True, timeout=3 * 3600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert f"Report: {root / 'reports' / 'index.html'}" in out.stdout
    rows = json.loads((root / "reports" / "metrics.json").read_text())["rows"]
    assert set(rows) == {"simple", "urban"}
    for suite, worlds in rows.items():
        for world, methods in worlds.items():
            bc, planner = methods["bc"], methods["planner"]
            assert (bc["n_seeds"], bc["n_trials"]) == (3, 3 * 3 * 50), (suite, world)
            assert planner["n_trials"] == 3 * 50, (suite, world)  # no training: run once
            assert bc["success_seed_mean"] >= 0.8, (suite, world, bc["success_seed_mean"])
            assert planner["success_rate"] >= 0.95, (suite, world)
