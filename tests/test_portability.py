"""Portable results: the pinned CPU dispatch, its checks, its record, and one seed giving the
same bytes at two forced dispatch levels (pretrain weights, evaluation trials)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from conftest import REPO_ROOT
from data_factories import make_dataset
from eval_factories import eval_task_demos, make_checkpoint, write_demo_dataset

from bcnav_pipeline import portability

PROBE = Path(__file__).with_name("portability_probe.py")

LOWER_LEVEL = {
    "ATEN_CPU_CAPABILITY": "default",
    "NUMBA_CPU_NAME": "generic",
    "NPY_DISABLE_CPU_FEATURES": "SSSE3 SSE41 POPCNT SSE42 AVX F16C FMA3 AVX2",
    "MKL_CBWR": "COMPATIBLE",
    "OPENBLAS_CORETYPE": "Prescott",
}
"""Forced dispatch below the host's (this test's stand-in for another machine): torch's
generic kernels, numba's generic x86-64, numpy's SSE3 loops, MKL's SSE2 branch, OpenBLAS's
Prescott kernels. The host level is whatever the libraries pick on this CPU."""


def _clean_environment(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in portability.PINNED_ENVIRONMENT and k != portability.MODE_VARIABLE}
    env["PYTHONPATH"] = os.pathsep.join([str(REPO_ROOT), os.environ.get("PYTHONPATH", "")])
    return {**env, **extra}


def _python(code: str, **env: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], env=_clean_environment(**env),
                          capture_output=True, text=True, timeout=300)


def test_this_test_process_runs_pinned() -> None:
    portability.require()
    described = portability.describe()
    assert described["mode"] == portability.LEVEL
    assert described["problems"] == []
    assert described["environment"]["MKL_CBWR"] == "COMPATIBLE"
    assert described["cpu"]["machine"] in ("x86_64", "AMD64")


def test_importing_the_package_overrides_forced_levels() -> None:
    code = ("import json, bcnav_pipeline, numpy, torch, numba, scipy.linalg\n"
            "from bcnav_pipeline import portability\n"
            "portability.require()\n"
            "print(json.dumps(portability.describe()['libraries']))")
    out = _python(code, **LOWER_LEVEL)
    assert out.returncode == 0, out.stderr
    libraries = json.loads(out.stdout)
    assert libraries["torch"]["cpu_capability"] == "AVX2"
    assert (libraries["numba"]["target_cpu"], libraries["numba"]["target_features"]) == (
        "x86-64-v3", "")
    assert "AVX2" in libraries["numpy"]["dispatch_enabled"]
    assert not [f for f in libraries["numpy"]["dispatch_enabled"] if f.startswith("AVX512")]
    assert set(libraries["openblas"].values()) == {"Haswell"}


def test_a_process_that_loaded_numpy_first_is_refused() -> None:
    code = ("import numpy, bcnav_pipeline\n"
            "from bcnav_pipeline import portability\n"
            "portability.require()")
    out = _python(code)
    assert out.returncode != 0
    assert "PortabilityError: not running pinned to x86-64-v3" in out.stderr
    assert "MKL_CBWR='COMPATIBLE'" in out.stderr
    native = _python(code, BCNAV_PORTABILITY="native")
    assert native.returncode == 0, native.stderr


def test_cpus_below_the_level_are_refused(monkeypatch) -> None:
    monkeypatch.setattr(portability, "cpu_info", lambda: {"flags": "sse2 sse4_2 avx"})
    with pytest.raises(portability.PortabilityError, match="the CPU lacks ssse3, popcnt, cx16, avx2"):
        portability.require()


def test_glibc_tunables_masking_fma_are_refused(monkeypatch) -> None:
    monkeypatch.setenv("GLIBC_TUNABLES", "glibc.cpu.hwcaps=-AVX2,-FMA")
    with pytest.raises(portability.PortabilityError, match="GLIBC_TUNABLES masks -AVX2, -FMA"):
        portability.require()


def test_a_misspelt_mode_is_refused(monkeypatch) -> None:
    monkeypatch.setenv(portability.MODE_VARIABLE, "avx512")
    with pytest.raises(portability.PortabilityError, match="BCNAV_PORTABILITY='avx512'"):
        portability.require()


def test_native_mode_checks_nothing_and_is_recorded(monkeypatch) -> None:
    monkeypatch.setenv(portability.MODE_VARIABLE, "native")
    monkeypatch.setattr(portability, "cpu_info", lambda: {"flags": "sse2"})
    portability.require()
    assert portability.describe()["mode"] == "native"
    assert portability.worker_environment() == {portability.MODE_VARIABLE: "native"}


def test_worker_environment_carries_the_pins() -> None:
    env = portability.worker_environment()
    assert env[portability.MODE_VARIABLE] == portability.LEVEL
    assert {k: env[k] for k in portability.PINNED_ENVIRONMENT} == portability.PINNED_ENVIRONMENT


def test_run_json_records_the_cpu_and_the_dispatch_levels(fake_project) -> None:
    from bcnav_pipeline.pipeline import run_stage
    from bcnav_pipeline.project import open_project
    from conftest import fake_registry

    run_stage(open_project(root=fake_project, registry=fake_registry()), "numbers")
    record = json.loads((fake_project / "stages/numbers/run.json").read_text())["platform"]
    assert record["mode"] == "x86-64-v3"
    assert record["cpu"]["model"] == portability.cpu_info().get("model name")
    assert "avx2" in record["cpu"]["flags"]
    assert record["environment"]["ATEN_CPU_CAPABILITY"] == "avx2"
    assert record["libraries"]["numpy"]["dispatch_enabled"][-1] == "AVX2"
    assert record["problems"] == []


def _tiny_project(root: Path) -> Path:
    """Planner datasets for pretrain, fixed (untrained) finetuned checkpoints and human demos
    for evaluate, on the built-in simple suite."""
    root.mkdir(parents=True)
    params = {
        "suites": {"simple": {"train_world": "simple_train", "test_world": "simple_test"}},
        "train": {"methods": ["bc", "bojarski", "pfeiffer"], "seeds": [0], "workers": 1,
                  "pretrain": {"epochs": 2}},
        "evaluate": {"methods": ["bc", "bojarski", "pfeiffer", "planner"], "trials_per_task": 1,
                     "max_decisions": 3, "decision_time_s": 2.0, "workers": 1},
    }
    (root / "params.yaml").write_text(yaml.safe_dump(params))
    make_dataset(root / "datasets/simple/planner_train", kind="train", num_episodes=3, num_frames=5)
    make_dataset(root / "datasets/simple/planner_raw", kind="raw", num_episodes=2, num_frames=12)
    for method in ("bc", "bojarski", "pfeiffer"):
        make_checkpoint(root / f"stages/finetune/simple/{method}/seed-0", method)
    write_demo_dataset(root / "datasets/simple/human_eval_raw",
                       eval_task_demos(["simple_train", "simple_test"]))
    return root


def _probe_pair(template: Path, folder: Path, **mode: str) -> tuple[dict, dict]:
    """The probe at the host level and at LOWER_LEVEL, side by side, each on its own copy."""
    runs = {}
    for level, forced in (("host", {}), ("lower", LOWER_LEVEL)):
        root = folder / level
        shutil.copytree(template, root)
        runs[level] = subprocess.Popen([sys.executable, str(PROBE), str(root)],
                                       env=_clean_environment(**forced, **mode),
                                       stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    results = {}
    for level, process in runs.items():
        stdout, stderr = process.communicate(timeout=600)
        assert process.returncode == 0, stderr[-3000:]
        results[level] = json.loads(stdout.strip().splitlines()[-1])
    return results["host"], results["lower"]


@pytest.mark.slow
def test_one_seed_gives_the_same_bytes_at_two_dispatch_levels(tmp_path) -> None:
    template = _tiny_project(tmp_path / "template")

    host, lower = _probe_pair(template, tmp_path / "native", BCNAV_PORTABILITY="native")
    assert host["platform"]["libraries"]["torch"]["cpu_capability"] != "DEFAULT"
    assert lower["platform"]["libraries"]["torch"]["cpu_capability"] == "DEFAULT"
    # unpinned, the levels matter: otherwise the comparison below would prove nothing
    assert len(host["weights"]) == 3
    assert all(host["weights"][run] != lower["weights"][run] for run in host["weights"])
    assert (host["trials"], host["rollouts"]) != (lower["trials"], lower["rollouts"])

    host, lower = _probe_pair(template, tmp_path / "pinned")
    for result in (host, lower):
        assert result["platform"]["mode"] == "x86-64-v3"
        assert result["platform"]["problems"] == []
    assert host["weights"] == lower["weights"]
    assert host["trials"] == lower["trials"]
    assert host["rollouts"] == lower["rollouts"]
