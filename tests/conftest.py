"""Shared fixtures. Every test runs offline and without a terminal."""

from __future__ import annotations

import atexit
import importlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]

os.environ.setdefault("HF_HUB_OFFLINE", "1")
os.environ.setdefault("HF_DATASETS_OFFLINE", "1")
os.environ.setdefault("DVC_NO_ANALYTICS", "1")
os.environ.setdefault("MPLBACKEND", "Agg")
# Before numpy, torch and numba load: pins their CPU dispatch (bcnav_pipeline.portability), so
# tests run the kernels the pipeline runs.
import bcnav_pipeline  # noqa: E402,F401
# LeRobotDataset loads copy parquet into the datasets cache; keep the tests' copies out of ~/.cache.
if "HF_DATASETS_CACHE" not in os.environ:
    _hf_cache = tempfile.mkdtemp(prefix="bcnav-test-hf-datasets-")
    os.environ["HF_DATASETS_CACHE"] = _hf_cache
    atexit.register(shutil.rmtree, _hf_cache, True)


@pytest.fixture
def repo_root() -> Path:
    return REPO_ROOT


@pytest.fixture
def fake_project(tmp_path, monkeypatch):
    """A temporary project root with params.yaml and the test-only stages as a plugin."""
    root = tmp_path / "project"
    root.mkdir()
    shutil.copy(REPO_ROOT / "params.yaml", root / "params.yaml")
    shutil.copy(Path(__file__).with_name("fake_stages_template.py"), root / "fake_stages.py")
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join([str(root), os.environ.get("PYTHONPATH", "")]))
    monkeypatch.setenv("BCNAV_STAGE_MODULES", "fake_stages")
    monkeypatch.delenv("BCNAV_STAGE_PLUGINS", raising=False)
    monkeypatch.delenv("BCNAV_ROOT", raising=False)
    monkeypatch.delenv("BCNAV_PARAMS", raising=False)
    sys.modules.pop("fake_stages", None)
    importlib.invalidate_caches()
    return root


def fake_registry():
    from bcnav_pipeline.pipeline import Registry

    module = importlib.import_module("fake_stages")
    return Registry(list(module.STAGES))
