"""The whole pipeline on the smoke profile in fresh ``git clone``s of this repository, as a new
user runs it: once with ``bcnav stage run all --params params/smoke.yaml``, once with ``dvc
repro`` at the root of a clone whose params.yaml holds the merged smoke values (DVC reads
params.yaml only). Both must write identical reports/metrics.json and datasets; then ``dvc
status``, ``dvc metrics show``, ``dvc params diff``, ``dvc dag``, the agreement of ``bcnav stage
status`` and ``dvc status`` (``dvc commit -f`` after a run by bcnav), ``bcnav study demos``, and
``dvc exp run -S`` / ``dvc exp show``.

What is cloned is the committed HEAD of the repository holding this file (uncommitted changes
are not tested). The clones do not run scripts/setup.sh (a new venv is a long install): they
reuse this test's interpreter and its venv's ``bcnav`` and ``dvc``, with ``PYTHONPATH=<clone>``
so that every ``bcnav`` (also the ones DVC runs) imports the clone's code; the test checks it.
"""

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
STAGES = ("generate_planner_demos", "ingest_human_demos", "segment", "augment", "pretrain", "finetune",
          "evaluate", "report")
TIMEOUT = 1800

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(shutil.which("dvc", path=str(BIN)) is None, reason="dvc not installed"),
    pytest.mark.skipif(shutil.which("git") is None, reason="git not installed"),
    pytest.mark.skipif(not (REPO / ".git").exists(), reason="not a git checkout"),
]


def _env(root: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("BCNAV_", "GIT_", "DVC_"))}
    env.update(
        CI="true",
        HF_HUB_OFFLINE="1",
        DVC_NO_ANALYTICS="1",
        DVC_SITE_CACHE_DIR=str(root.parent / f".dvc-site-{root.name}"),
        PYTHONPATH=str(root),
        PATH=f"{BIN}{os.pathsep}{env['PATH']}",
        GIT_AUTHOR_NAME="bcnav test", GIT_AUTHOR_EMAIL="test@bcnav.invalid",
        GIT_COMMITTER_NAME="bcnav test", GIT_COMMITTER_EMAIL="test@bcnav.invalid",
    )
    return env


class Clone:
    def __init__(self, root: Path) -> None:
        # a checkout owned by another user (a CI runner's, say) is "dubious" to git, which then
        # refuses to clone it; safe.directory is honoured only in global (or system) config
        trust = root.parent / f".gitconfig-{root.name}"
        trust.write_text("[safe]\n\tdirectory = *\n")
        subprocess.run(["git", "clone", "-q", str(REPO), str(root)], check=True, timeout=120,
                       env={**os.environ, "GIT_CONFIG_GLOBAL": str(trust)})
        self.root = root
        self.env = _env(root)
        self.git("config", "user.name", "bcnav test")
        self.git("config", "user.email", "test@bcnav.invalid")

    def run(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        out = subprocess.run(list(args), cwd=self.root, env=self.env, capture_output=True, text=True,
                             timeout=TIMEOUT)
        if check:
            assert out.returncode == 0, f"{args}: {(out.stdout + out.stderr)[-4000:]}"
        return out

    def git(self, *args: str) -> subprocess.CompletedProcess:
        return self.run("git", *args)

    def dvc(self, *args: str, check: bool = True) -> subprocess.CompletedProcess:
        return self.run("dvc", *args, check=check)

    def bcnav(self, *args: str) -> subprocess.CompletedProcess:
        return self.run("bcnav", *args)

    def json(self, rel: str):
        return json.loads((self.root / rel).read_text())

    def set_params(self, **dotted) -> None:
        data = yaml.safe_load((self.root / "params.yaml").read_text())
        for key, value in dotted.items():
            node = data
            *parents, last = key.split("__")
            for part in parents:
                node = node[part]
            node[last] = value
        (self.root / "params.yaml").write_text(yaml.safe_dump(data, sort_keys=False))

    def stage_status(self) -> list[str]:
        lines = self.bcnav("stage", "status").stdout.splitlines()
        return [line.split()[0] for line in lines if "up to date" not in line]


def _numbers(data, prefix: str = "") -> dict[str, float]:
    """Nested metrics flattened to dotted names, without the nulls (DVC leaves them out)."""
    if isinstance(data, dict):
        return {k: v for key, value in data.items() for k, v in _numbers(value, f"{prefix}{key}.").items()}
    return {} if data is None else {prefix[:-1]: data}


def _dataset_hashes(root: Path) -> dict[str, str]:
    from bcnav_pipeline.data import dataset_content_hash

    return {
        str(info.parent.parent.relative_to(root)): dataset_content_hash(info.parent.parent)
        for info in sorted((root / "datasets").glob("*/*/meta/info.json"))
    }


def test_fresh_clone_dvc_repro_metrics_experiments_and_the_study(tmp_path):
    cli, repo = Clone(tmp_path / "cli"), Clone(tmp_path / "dvc")
    # DVC reads params.yaml only: the clone's params.yaml holds the merged smoke values
    params = load_params([repo.root / "params.yaml", repo.root / "params" / "smoke.yaml"])
    (repo.root / "params.yaml").write_text(yaml.safe_dump(params.model_dump(mode="json"), sort_keys=False))
    repo.git("commit", "-qam", "smoke profile")
    for clone in (cli, repo):
        imported = clone.run(sys.executable, "-c", "import bcnav_pipeline; print(bcnav_pipeline.__file__)")
        assert Path(imported.stdout.strip()).is_relative_to(clone.root)
        assert (clone.root / ".dvc" / "config").is_file()

    # the README's first command's second half (the smoke profile), beside a real `dvc repro`
    run_all = subprocess.Popen(["bcnav", "stage", "run", "all", "--params", "params/smoke.yaml"],
                               cwd=cli.root, env=cli.env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True)
    try:
        repro = repo.dvc("repro")
        cli_out, cli_err = run_all.communicate(timeout=TIMEOUT)
    finally:  # a failed `dvc repro` leaves no pipeline running into the tests after this one
        if run_all.poll() is None:
            run_all.kill()
            run_all.communicate()
    assert run_all.returncode == 0, cli_err[-3000:]
    assert all(f"Running stage '{s}'" in repro.stdout for s in STAGES), repro.stdout[-3000:]
    for clone in (cli, repo):
        assert (clone.root / "reports" / "index.html").stat().st_size > 10_000
        for stage in STAGES:
            assert clone.json(f"stages/{stage}/run.json")["status"] == "succeeded"
    assert (cli.root / "reports/metrics.json").read_bytes() == (repo.root / "reports/metrics.json").read_bytes()
    hashes = _dataset_hashes(repo.root)
    assert set(hashes) >= {f"datasets/{s}/{d}" for s in ("simple", "urban") for d in (
        "planner_raw", "human_raw", "human_eval_raw", "planner_train", "human_train", "eval_rollouts")}
    assert _dataset_hashes(cli.root) == hashes

    # nothing to do, and DVC and bcnav agree
    assert "Running stage" not in repo.dvc("repro").stdout
    assert json.loads(repo.dvc("status", "--json").stdout) == {}
    assert repo.stage_status() == []
    headline = repo.json("reports/headline.json")
    assert headline == repo.json("reports/metrics.json")["headline"]
    shown = json.loads(repo.dvc("metrics", "show", "--json").stdout)
    metric = next(iter(shown.values()))["data"]["reports/headline.json"]["data"]
    assert _numbers(metric) == _numbers(headline) and "simple.simple_train.bc.success" in _numbers(metric)
    assert repo.dvc("params", "diff").stdout.strip() == ""
    dag = repo.dvc("dag").stdout
    assert all(s in dag for s in STAGES)
    # the results are committed as a user would: dvc.lock in git, every output (the metric
    # too) in DVC's cache, nothing generated in git
    repo.git("add", "dvc.lock")
    assert repo.git("status", "--porcelain").stdout.strip().splitlines() == ["A  dvc.lock"]
    repo.git("commit", "-qm", "smoke results")

    # a params edit run by bcnav: DVC sees new outputs until `dvc commit -f` (the README)
    repo.set_params(evaluate__trials_per_task=2)
    diff = json.loads(repo.dvc("params", "diff", "--json").stdout)
    assert diff["params.yaml"]["evaluate.trials_per_task"] == {"old": 1, "new": 2, "diff": 1}
    repo.bcnav("stage", "run", "all")
    assert set(json.loads(repo.dvc("status", "--json").stdout)) == {"evaluate", "report"}
    repo.dvc("commit", "-f")
    assert json.loads(repo.dvc("status", "--json").stdout) == {}
    assert repo.stage_status() == []
    assert "Running stage" not in repo.dvc("repro").stdout
    repo.git("commit", "-qam", "two trials per task")

    # the data-efficiency study (smoke: 1 and 2 demos per task): only the new count's
    # count-dependent stages run; the report gains its section
    study = repo.bcnav("study", "demos")
    record = repo.json("stages/study/demos/study.json")
    assert record["counts"] == [1, 2]
    assert set(record["runs"]["1"]["stages"].values()) == {"skipped"}
    assert record["runs"]["2"]["stages"]["generate_planner_demos"] == "carried"
    sub = repo.root / "stages/study/demos-2/stages"
    assert json.loads((sub / "pretrain/run.json").read_text())["units"]["computed"] == []
    assert json.loads((sub / "segment/run.json").read_text())["units"]["computed"] == ["simple/human", "urban/human"]
    assert json.loads((sub / "ingest_human_demos/run.json").read_text())["units"] == {
        "reused": ["simple/eval", "urban/eval"], "computed": ["simple/human", "urban/human"]}
    assert 'id="study-missing"' not in (repo.root / "reports/index.html").read_text()
    assert set(repo.json("reports/metrics.json")["study"]["simple"]["simple_train"]) == {"1", "2"}
    assert "study done" in study.stdout
    # DVC sees the rebuilt report; `dvc repro` reruns the report only, with the same bytes
    assert set(json.loads(repo.dvc("status", "--json").stdout)) == {"report"}
    before = (repo.root / "reports/metrics.json").read_bytes()
    again = repo.dvc("repro").stdout
    assert "Running stage 'report'" in again and again.count("Running stage") == 1
    assert (repo.root / "reports/metrics.json").read_bytes() == before
    repo.git("add", "dvc.lock")
    repo.git("commit", "-qm", "study")

    # an experiment: back to one trial per task; dvc exp show lists its headline metrics
    repo.dvc("exp", "run", "-S", "evaluate.trials_per_task=1")
    exps = json.loads(repo.dvc("exp", "show", "--json").stdout)
    runs = [rev for entry in exps for exp in (entry.get("experiments") or []) for rev in exp["revs"]]
    assert len(runs) == 1
    data = runs[0]["data"]
    assert data["params"]["params.yaml"]["data"]["evaluate"]["trials_per_task"] == 1
    assert _numbers(data["metrics"]["reports/headline.json"]["data"]) == _numbers(headline)
