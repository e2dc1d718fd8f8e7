"""The paper-scale run (deselected by default; `pytest -m paper_scale`, about 8-10 minutes on
2 cores): `bcnav stage run all` on the default params in a fresh project, ending with the report,
and the method's headline numbers in the range the paper reports."""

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
    metrics = json.loads((root / "reports" / "metrics.json").read_text())
    for suite, worlds in metrics.items():
        for world, methods in worlds.items():
            assert methods["bc"]["n_trials"] == 150, (suite, world)
            assert methods["bc"]["success_rate"] >= 0.8, (suite, world, methods["bc"]["success_rate"])
            assert methods["planner"]["success_rate"] >= 0.95, (suite, world)
