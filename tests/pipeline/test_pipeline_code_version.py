"""Code versions from imports: a stage's code is every package file its module reaches."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from bcnav_pipeline.pipeline import Stage
from bcnav_pipeline.pipeline.fingerprint import code_version
from bcnav_pipeline.pipeline.imports import CodeGraph, package_dir
from conftest import REPO_ROOT

STAGE_NAMES = ("generate_planner_demos", "ingest_human_demos", "segment", "augment", "pretrain",
               "finetune", "evaluate", "report")


def stage_in(module: str, name: str = "s") -> Stage:
    """A stage whose ``run`` lives in ``module`` (nothing is imported: only the name counts)."""

    def run(ctx) -> None:
        """Nothing."""

    run.__module__ = module
    return Stage(name=name, run=run)


BUILTIN = {name: stage_in(f"bcnav_pipeline.stages.{name}", name) for name in STAGE_NAMES}


@pytest.fixture(scope="module")
def package_copy(tmp_path_factory) -> Path:
    dest = tmp_path_factory.mktemp("src") / "bcnav_pipeline"
    shutil.copytree(package_dir(), dest, ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def versions(folder: Path) -> dict[str, str]:
    graph = CodeGraph(folder)
    return {name: code_version(stage, graph) for name, stage in BUILTIN.items()}


def stale_after_editing(folder: Path, rel: str) -> set[str]:
    """Stages whose code version changes when ``rel`` (inside the package) is edited."""
    before = versions(folder)
    path = folder / rel
    original = path.read_bytes()
    try:
        path.write_bytes(original + b"\n# an edit\n")
        after = versions(folder)
    finally:
        path.write_bytes(original)
    return {name for name in before if before[name] != after[name]}


@pytest.mark.parametrize(
    "rel, must_be_stale",
    [
        ("viz/maps.py", {"report"}),  # the report draws its maps through viz
        ("training/checkpoint.py", {"evaluate", "pretrain", "finetune"}),  # evaluate loads checkpoints
        ("data/reader.py", {"pretrain", "segment", "augment"}),  # pretrain reads through data
        ("policies/bc/modeling_bc.py", {"pretrain", "finetune", "evaluate"}),  # a registry string
        ("worlds/builtin/simple_train.yaml", {"generate_planner_demos", "evaluate", "report"}),  # data
        ("stages/segment.py", {"segment", "augment"}),  # augment imports segment's constants
    ],
)
def test_editing_a_reached_module_makes_the_stage_stale(package_copy, rel, must_be_stale):
    assert must_be_stale <= stale_after_editing(package_copy, rel)


def test_only_the_stages_that_reach_a_module_go_stale(package_copy):
    assert stale_after_editing(package_copy, "viz/maps.py") == {"report"}
    assert stale_after_editing(package_copy, "stages/report.py") == {"report"}
    # the report's page and its loaders are the report's alone: rewording it re-evaluates nothing
    assert stale_after_editing(package_copy, "report/templates/report.html.jinja") == {"report"}
    assert stale_after_editing(package_copy, "report/loaders.py") == {"report"}


@pytest.mark.parametrize(
    "rel",
    ["cli/world.py", "benchmarks/nav.py", "pipeline/runner.py", "stages/__init__.py"],
)
def test_editing_a_module_no_stage_reaches_leaves_every_stage_as_it_was(package_copy, rel):
    assert stale_after_editing(package_copy, rel) == set()


def test_version_is_part_of_the_code_version():
    assert code_version(stage_in("bcnav_pipeline.stages.segment")) != code_version(
        Stage(name="s", run=stage_in("bcnav_pipeline.stages.segment").run, version=2))


def write_package(root: Path, files: dict[str, str]) -> Path:
    for rel, text in files.items():
        path = root / "toypkg" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    return root / "toypkg"


def test_which_imports_count(tmp_path):
    folder = write_package(tmp_path, {
        "__init__.py": "",
        "stage.py": (
            "from typing import TYPE_CHECKING\n"
            "from . import relative\n"
            "from .sub.deep import thing\n"
            "if TYPE_CHECKING:\n"
            "    import toypkg.typing_only\n"
            "_PKG = 'toypkg'\n"
            "REGISTRY = {'m': f'{_PKG}.by_string:Model', 'n': _PKG + '.by_plus'}\n"
            "def run(ctx):\n"
            "    import toypkg.lazy\n"
            "    return 'toypkg.not_a_module'\n"
        ),
        "relative.py": "",
        "sub/__init__.py": "",
        "sub/deep.py": "import toypkg.transitive\nthing = 1\n",
        "transitive.py": "",
        "typing_only.py": "",
        "by_string.py": "",
        "by_plus.py": "",
        "lazy.py": "",
        "unreached.py": "",
        "data/table.yaml": "a: 1\n",  # a data folder beside a reached module
        "sub/notes.txt": "x\n",
        "other/__init__.py": "",  # a package nobody imports: its data do not count
        "other/more.yaml": "b: 2\n",
    })
    files = {p.relative_to(folder).as_posix() for p in CodeGraph(folder, package="toypkg").code_files("toypkg.stage")}
    assert files == {
        "__init__.py", "stage.py", "relative.py", "sub/__init__.py", "sub/deep.py",
        "transitive.py", "by_string.py", "by_plus.py", "lazy.py", "data/table.yaml", "sub/notes.txt",
    }


def test_status_goes_stale_when_a_reached_package_module_changes(tmp_path):
    """The CLI on a copy of the package: run a plugin stage that imports viz lazily, then edit
    viz (stale) and a module nothing reaches (still up to date)."""
    src = tmp_path / "src"
    shutil.copytree(package_dir(), src / "bcnav_pipeline", ignore=shutil.ignore_patterns("__pycache__"))
    root = tmp_path / "project"
    root.mkdir()
    shutil.copy(REPO_ROOT / "params.yaml", root / "params.yaml")
    (root / "draw_stage.py").write_text(
        "from bcnav_pipeline.pipeline import Stage\n"
        "def _draw():\n"
        "    from bcnav_pipeline.viz import maps\n"
        "def run(ctx):\n"
        "    ctx.output_path('stages/draw/done.txt').write_text('ok')\n"
        "STAGE = Stage(name='draw', run=run, outputs=lambda p: ['stages/draw/done.txt'])\n"
    )
    env = {**os.environ, "CI": "true", "PYTHONPATH": f"{src}{os.pathsep}{root}",
           "BCNAV_STAGE_MODULES": "draw_stage"}
    script = (
        "import json, sys\n"
        "from bcnav_pipeline.project import open_project\n"
        "from bcnav_pipeline.pipeline import run_all, status\n"
        "project = open_project()\n"
        "if sys.argv[1] == 'run': run_all(project)\n"
        "print(json.dumps({s.name: s.reasons for s in status(project)}))\n"
    )

    def call(action: str) -> dict:
        out = subprocess.run([sys.executable, "-c", script, action], cwd=root, env=env,
                             capture_output=True, text=True, timeout=120)
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout.strip().splitlines()[-1])

    assert call("run") == {"draw": []}
    (src / "bcnav_pipeline/cli/world.py").write_text((src / "bcnav_pipeline/cli/world.py").read_text() + "\n#\n")
    assert call("status") == {"draw": []}
    (src / "bcnav_pipeline/viz/maps.py").write_text((src / "bcnav_pipeline/viz/maps.py").read_text() + "\n#\n")
    assert call("status") == {"draw": ["code changed: bcnav_pipeline/viz/maps.py"]}


def _package_imports(path: Path) -> set[str]:
    import ast

    names = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.update([node.module, *(f"{node.module}.{alias.name}" for alias in node.names)])
    return {n for n in names if n.startswith("bcnav_pipeline")}


def test_the_pipeline_sits_below_the_library_and_above_nothing_but_config_and_portability():
    folder = package_dir()
    glue = {"project.py"}  # opens a project with the built-in stages (CLI side)
    for path in sorted(folder.rglob("*.py")):
        rel = path.relative_to(folder).as_posix()
        imports = _package_imports(path)
        if rel.startswith("pipeline/"):
            # portability: a leaf module (no package imports) whose CPU record run.json holds
            allowed = ("bcnav_pipeline.pipeline", "bcnav_pipeline.config", "bcnav_pipeline.portability")
            outside = {n for n in imports if not n.startswith(allowed)}
            assert outside == set(), rel
        # study/: runs the pipeline once per demo count, a command above it like cli/
        elif not rel.startswith(("stages/", "cli/", "study/")) and rel not in glue:
            assert not {n for n in imports if n.startswith("bcnav_pipeline.pipeline")}, rel
