"""Stage ``report``: ``reports/index.html`` (one self-contained page), ``reports/metrics.json``
(the same numbers), ``reports/headline.json`` (the headline seed means alone: the DVC metric
that ``dvc metrics show`` and ``dvc exp show`` list) and ``reports/figures/``.

Reads the trials table and the held-out human demonstrations of every suite, and, when
``bcnav study demos`` has written it, the data-efficiency study's trials (an optional input:
part of the fingerprint, not a DVC dependency). Provenance (stage
``run.json`` files, dataset summaries, git SHA) is read as found and is not part of the
fingerprint: it changes whenever an upstream stage reruns, which reruns this stage anyway.
"""

from __future__ import annotations

import json

import pandas as pd

from bcnav_pipeline.config import result_keys, result_params
from bcnav_pipeline.evaluation import files
from bcnav_pipeline.pipeline import Stage, StageContext, StageInputError
from bcnav_pipeline.pipeline.provenance import git_dirty, git_sha, package_versions
from bcnav_pipeline.report import loaders
from bcnav_pipeline.report.build import ReportInputs, build_report
from bcnav_pipeline.report.study import STUDY_TRIALS, load_study
from bcnav_pipeline.worlds import WorldFileError, load_world

HTML = "reports/index.html"
METRICS = "reports/metrics.json"
HEADLINE = "reports/headline.json"
FIGURES = "reports/figures"


def _inputs(params) -> list[str]:
    return [p for suite in params.suites
            for p in (files.trials_path(suite), files.human_eval_path(suite))]


def run(ctx: StageContext) -> None:
    """Build the HTML report and metrics.json from the evaluation trials."""
    p = ctx.params
    tables, demos, worlds = [], {}, {}
    for suite, pair in p.suites.items():
        try:
            tables.append(files.load_trials(ctx.input_path(files.trials_path(suite))))
            demos.update(files.load_human_demos(ctx.input_path(files.human_eval_path(suite))))
            for name in (pair.train_world, pair.test_world):
                worlds[name] = load_world(name, robot=p.sim.robot)
        except (ValueError, WorldFileError) as exc:
            raise StageInputError(str(exc)) from None
    study = None
    if (ctx.root / STUDY_TRIALS).exists():
        try:
            study = load_study(ctx.input_path(STUDY_TRIALS))
        except ValueError as exc:
            raise StageInputError(str(exc)) from None
    inputs = ReportInputs(
        trials=pd.concat(tables, ignore_index=True),
        worlds=worlds,
        human_demos=demos,
        params=result_params(p),
        protocol=loaders.protocol(p),
        datasets=loaders.dataset_summaries(ctx.root, list(p.suites)),
        stage_runs=loaders.stage_runs(ctx.root),
        provenance=loaders.provenance(git_sha(ctx.root), git_dirty(ctx.root), package_versions()),
        study=study,
    )
    artifacts = build_report(inputs, p.report, n_points=p.evaluate.path_resample_points)
    ctx.output_path(HTML).write_text(artifacts.html, encoding="utf-8")
    ctx.output_path(METRICS).write_text(
        json.dumps(artifacts.metrics, indent=2, sort_keys=True, allow_nan=False) + "\n")
    ctx.output_path(HEADLINE).write_text(
        json.dumps(artifacts.metrics["headline"], indent=2, sort_keys=True, allow_nan=False) + "\n")
    figures_dir = ctx.output_path(FIGURES)
    figures_dir.mkdir(parents=True, exist_ok=True)
    for name, data in sorted(artifacts.figures.items()):
        (figures_dir / name).write_bytes(data)
    ctx.record("trials", len(inputs.trials))
    ctx.record("study_counts", sorted(study) if study else [])
    ctx.record("html_bytes", len(artifacts.html.encode("utf-8")))
    ctx.record_seed("bootstrap", 0)


STAGE = Stage(
    name="report",
    # the page states every param a result depends on (and the counts the study runs)
    params=result_keys(),
    inputs=_inputs,
    optional_inputs=lambda params: [STUDY_TRIALS],
    outputs=lambda params: [HTML, METRICS, HEADLINE, FIGURES],
    metrics=(HEADLINE,),
    run=run,
)
