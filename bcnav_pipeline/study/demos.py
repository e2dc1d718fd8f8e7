"""The data-efficiency study: bc fine-tuned on 1, 2, 4, ... human demonstrations per task.

``bcnav study demos`` runs, for every count k in ``study.demo_counts`` plus the main run's
``ingest.demos_per_task``:

* k = ``ingest.demos_per_task``: the main project itself (every stage but ``report``, cached
  as ``bcnav stage run all`` caches it);
* any other k: a *sub-project* at ``stages/study/demos-<k>/`` (its own ``params.yaml``: the
  main params with ``ingest.demos_per_task: k`` and only bc trained and evaluated), run through
  the same runner with the main project as *parent* (:mod:`bcnav_pipeline.pipeline.runner`).
  A stage whose fingerprint equals the parent's takes the parent's outputs over as hard links
  (``generate_planner_demos``); a stage that runs reuses the parent's units with the same
  digest (the held-out references in ``ingest_human_demos``, the planner datasets in
  ``segment`` and ``augment``, the bc runs in ``pretrain``), so only the fine-tuning demos, the
  human datasets, ``finetune`` (bc) and ``evaluate`` (bc) are computed per count. Each sub-project keeps its own records, so a rerun of the study with
  nothing changed runs nothing.

Then the bc trials of every count go to ``stages/study/demos/trials.parquet`` (column
``human_demos``), which the ``report`` stage reads when present (an optional input), and the
report reruns: its study section plots target clearance, MHD⁻¹ and success against the count,
with bc without fine-tuning and the held-out humans of the main run as reference lines.
``stages/study/demos/study.json`` records the counts, seeds and wall times.

The scripted human stand-in draws demonstration i of a task from its own seed, so the k
demonstrations of a smaller count are the first k of a larger one. The held-out humans
(``ingest.eval_demos_per_task``) are the same for every count.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pandas as pd
import yaml

from bcnav_pipeline.config import Params
from bcnav_pipeline.evaluation import methods
from bcnav_pipeline.pipeline import Project, RunResult, StageInputError, run_all, run_stage
from bcnav_pipeline.pipeline.context import ProgressFactory, log_progress
from bcnav_pipeline.pipeline.outputs import write_json_atomic
from bcnav_pipeline.evaluation.files import load_trials, trials_path
from bcnav_pipeline.report.study import STUDY_COUNT_COLUMN, STUDY_TRIALS

log = logging.getLogger(__name__)

STUDY_DIR = "stages/study"
RESULTS_DIR = f"{STUDY_DIR}/demos"
STUDY_JSON = f"{RESULTS_DIR}/study.json"
REPORT = "report"
#: The column of the study's trials table that holds the number of human demos per task.
COUNT_COLUMN = STUDY_COUNT_COLUMN


def counts(params: Params) -> list[int]:
    """The study's demonstration counts: ``study.demo_counts`` and the main run's, sorted."""
    return sorted({*params.study.demo_counts, params.ingest.demos_per_task})


def sub_root(root: Path, count: int) -> Path:
    return root / STUDY_DIR / f"demos-{count}"


def sub_params(params: Params, count: int) -> Params:
    """The main params with ``count`` human demos per task, only bc trained and evaluated."""
    data = params.model_dump(mode="json")
    data["ingest"]["demos_per_task"] = count
    data["train"]["methods"] = [methods.PROPOSED]
    data["evaluate"]["methods"] = [methods.PROPOSED]
    return Params.model_validate(data)


def check_study(params: Params) -> None:
    """Raise StageInputError (exit 2) when the study cannot run with these params."""
    if params.ingest.source != "scripted":
        raise StageInputError(
            "study demos: ingest.source is 'recordings'; the study varies ingest.demos_per_task, "
            "which only the scripted stand-in honours (set ingest.source: scripted)")
    if methods.PROPOSED not in params.train.methods or methods.PROPOSED not in params.evaluate.methods:
        raise StageInputError("study demos: train.methods and evaluate.methods must include bc")


def open_sub_project(main: Project, count: int) -> Project:
    """The sub-project of ``count``; writes its params.yaml (only when it changed)."""
    root = sub_root(main.root, count)
    root.mkdir(parents=True, exist_ok=True)
    params = sub_params(main.params, count)
    path = root / "params.yaml"
    text = ("# Written by `bcnav study demos`: the main project's params with "
            f"ingest.demos_per_task: {count}.\n"
            + yaml.safe_dump(params.model_dump(mode="json"), sort_keys=False))
    if not path.exists() or path.read_text() != text:
        path.write_text(text)
    return Project(root=root, params=params, registry=main.registry, params_files=(path,))


def _pipeline_stages(project: Project) -> list[str]:
    return [s.name for s in project.registry.ordered(project.params) if s.name != REPORT]


def _bc_trials(project: Project, count: int) -> pd.DataFrame:
    tables = []
    for suite in project.params.suites:
        path = project.root / trials_path(suite)
        try:
            table = load_trials(path)
        except ValueError as exc:
            raise StageInputError(str(exc)) from None
        tables.append(table[table["method"] == methods.PROPOSED])
    return pd.concat(tables, ignore_index=True).assign(**{COUNT_COLUMN: count})


def run_study(
    main: Project,
    progress: ProgressFactory = log_progress,
    on_stage: Callable[[int, RunResult], None] | None = None,
    reuse: bool = True,
) -> dict[str, Any]:
    """Run the study (module docstring); returns what ``study.json`` records."""
    check_study(main.params)
    record: dict[str, Any] = {"counts": counts(main.params), "main_count": main.params.ingest.demos_per_task,
                              "seeds": list(main.params.train.seeds), "runs": {}}
    t_start = time.perf_counter()
    tables: dict[int, pd.DataFrame] = {}
    with progress("study: demo counts", total=len(record["counts"])) as bar:
        main_count = main.params.ingest.demos_per_task
        # the main project first: the sub-projects take over and reuse what it made
        for count in [main_count, *(k for k in record["counts"] if k != main_count)]:
            t0 = time.perf_counter()
            is_main = count == main_count
            project = main if is_main else open_sub_project(main, count)
            results = run_all(project, progress=progress, reuse=reuse,
                              parent=None if is_main else main, only=_pipeline_stages(project),
                              on_stage=(lambda r, c=count: on_stage(c, r)) if on_stage else None)
            tables[count] = _bc_trials(project, count)
            record["runs"][str(count)] = {
                "root": "." if is_main else project.root.relative_to(main.root).as_posix(),
                "wall_s": round(time.perf_counter() - t0, 3),
                "stages": {r.name: r.status for r in results},
            }
            bar.advance()
    table = pd.concat([tables[k] for k in sorted(tables)], ignore_index=True)
    out = main.root / STUDY_TRIALS
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".parquet.tmp")
    table.to_parquet(tmp, index=False)
    tmp.replace(out)
    report = run_stage(main, REPORT, progress=progress, reuse=reuse)
    if on_stage:
        on_stage(main.params.ingest.demos_per_task, report)
    record["report"] = report.status
    record["wall_s"] = round(time.perf_counter() - t_start, 3)
    write_json_atomic(main.root / STUDY_JSON, record)
    return record
