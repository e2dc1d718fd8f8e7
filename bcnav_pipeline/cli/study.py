"""``bcnav study``: studies that run the pipeline several times with one value varied."""

from __future__ import annotations

from pathlib import Path

import typer

from bcnav_pipeline.cli._common import (
    ParamsOption,
    RootOption,
    SetOption,
    handle_errors,
    open_project_from_options,
    progress_factory,
)

app = typer.Typer(help="Studies over the pipeline (the data-efficiency study).", no_args_is_help=True)


@app.command("demos")
@handle_errors
def demos(
    counts: str = typer.Option(
        None, "--counts", help="Human demos per task to run, comma-separated (default: "
        "study.demo_counts); ingest.demos_per_task, the main run's count, is always added."),
    no_reuse: bool = typer.Option(
        False, "--no-reuse", help="Recompute every unit of work instead of carrying unchanged ones over."),
    root: Path | None = RootOption,
    params: list[Path] | None = ParamsOption,
    sets: list[str] | None = SetOption,
) -> None:
    """The data-efficiency study: bc fine-tuned on each number of human demos per task.

    Runs the pipeline once per count (the main project for ingest.demos_per_task, a cached
    sub-project under stages/study/demos-<k>/ for the others), reusing the planner data and
    pretraining; writes stages/study/demos/trials.parquet and rebuilds reports/index.html with
    the study's section. A rerun with nothing changed runs nothing."""
    from bcnav_pipeline.study.demos import counts as study_counts
    from bcnav_pipeline.study.demos import check_study, run_study

    overrides = list(sets or [])
    if counts is not None:
        overrides.append(f"study.demo_counts=[{counts}]")
    project = open_project_from_options(root, params, overrides)
    check_study(project.params)
    planned = study_counts(project.params)
    typer.echo(f"study demos: counts {', '.join(map(str, planned))} "
               f"(main run: {project.params.ingest.demos_per_task}), seeds "
               f"{', '.join(map(str, project.params.train.seeds))}")

    def show(count: int, result) -> None:
        if result.status == "skipped":
            state = "up to date"
        elif result.status == "carried":
            state = "taken over from the main run"
        else:
            state = f"ran in {result.duration_s:.1f} s ({'; '.join(result.reasons)})"
        typer.echo(f"[{count} demos] {result.name}: {state}")

    record = run_study(project, progress=progress_factory(), on_stage=show, reuse=not no_reuse)
    for count, run in record["runs"].items():
        typer.echo(f"{count} demos per task: {run['wall_s']:.1f} s ({run['root']})")
    typer.echo(f"study done in {record['wall_s']:.1f} s; results: {project.root / 'stages/study/demos/trials.parquet'}")
    typer.echo(f"Report: {project.root / 'reports' / 'index.html'}")
