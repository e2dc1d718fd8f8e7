"""``bcnav stage``: list, status and run the pipeline's stages."""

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

app = typer.Typer(help="List, inspect and run the pipeline's stages.", no_args_is_help=True)


@app.command("list")
@handle_errors
def list_stages(
    root: Path | None = RootOption,
    params: list[Path] | None = ParamsOption,
    sets: list[str] | None = SetOption,
) -> None:
    """Stages in dependency order, with their inputs and outputs."""
    project = open_project_from_options(root, params, sets)
    for index, stage in enumerate(project.registry.ordered(project.params), start=1):
        typer.echo(f"{index}. {stage.name}" + (f"  - {stage.summary()}" if stage.summary() else ""))
        typer.echo(f"     params:  {', '.join(stage.params) or '-'}")
        typer.echo(f"     inputs:  {', '.join(stage.inputs(project.params)) or '-'}")
        typer.echo(f"     outputs: {', '.join(stage.outputs(project.params)) or '-'}")


@app.command("status")
@handle_errors
def stage_status(
    root: Path | None = RootOption,
    params: list[Path] | None = ParamsOption,
    sets: list[str] | None = SetOption,
) -> None:
    """Whether each stage is up to date or stale, and why."""
    from bcnav_pipeline.pipeline import status

    project = open_project_from_options(root, params, sets)
    for item in status(project):
        state = "up to date" if item.up_to_date else "stale"
        line = f"{item.name:<26} {state}" + (f": {'; '.join(item.reasons)}" if item.reasons else "")
        if item.last_failure:
            failure = item.last_failure
            line += f" [last run failed at {failure.get('failed_at') or '?'}: {failure.get('error') or '?'}]"
        typer.echo(line)


@app.command("run")
@handle_errors
def run(
    name: str = typer.Argument(..., help="A stage name, or 'all' for every stale stage in order."),
    force: bool = typer.Option(False, "--force", help="Run even when up to date (with 'all': every stage)."),
    no_reuse: bool = typer.Option(
        False, "--no-reuse", help="Recompute every unit of work (training runs) instead of carrying "
        "unchanged ones over from the last run."),
    root: Path | None = RootOption,
    params: list[Path] | None = ParamsOption,
    sets: list[str] | None = SetOption,
) -> None:
    """Run a stage (or all stale stages); up-to-date stages are skipped unless --force."""
    from bcnav_pipeline.pipeline import run_all, run_stage

    project = open_project_from_options(root, params, sets)
    progress = progress_factory()

    def show(result) -> None:
        if result.status == "ran":
            typer.echo(f"{result.name}: ran in {result.duration_s:.1f} s ({'; '.join(result.reasons)})")
        else:
            typer.echo(f"{result.name}: up to date")

    if name == "all":
        results = run_all(project, force=force, progress=progress, on_stage=show, reuse=not no_reuse)
    else:
        results = [run_stage(project, name, force=force, progress=progress, reuse=not no_reuse)]
        show(results[0])
    if not results:
        typer.echo("no stages are registered")
    report = project.root / "reports" / "index.html"
    touched = {p for r in results for p in project.registry.get(r.name).outputs(project.params)}
    if "reports/index.html" in touched and report.exists():
        typer.echo(f"Report: {report}")
