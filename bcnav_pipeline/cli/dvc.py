"""``bcnav dvc``: keep dvc.yaml in step with the stage registry."""

from __future__ import annotations

from pathlib import Path

import typer

from bcnav_pipeline.cli._common import ParamsOption, RootOption, fail, handle_errors, open_project_from_options

app = typer.Typer(help="Generate or check dvc.yaml from the stage registry.", no_args_is_help=True)


@app.command("generate")
@handle_errors
def generate(root: Path | None = RootOption, params: list[Path] | None = ParamsOption) -> None:
    """Write dvc.yaml (one DVC stage per registered stage)."""
    from bcnav_pipeline.pipeline.dvc import render_dvc_yaml

    project = open_project_from_options(root, params, [])
    path = project.root / "dvc.yaml"
    text = render_dvc_yaml(project)
    tmp = path.with_suffix(".yaml.tmp")
    tmp.write_text(text)
    tmp.replace(path)
    typer.echo(f"wrote {path} ({len(project.registry.names())} stages)")


@app.command("check")
@handle_errors
def check(root: Path | None = RootOption, params: list[Path] | None = ParamsOption) -> None:
    """Exit 1 and list the differences when dvc.yaml and the registry disagree."""
    from bcnav_pipeline.pipeline.dvc import check_dvc_yaml

    project = open_project_from_options(root, params, [])
    problems = check_dvc_yaml(project)
    if problems:
        for problem in problems:
            typer.echo(problem, err=True)
        fail("dvc.yaml is out of date; run `bcnav dvc generate`", 1)
    typer.echo("dvc.yaml matches the stage registry")
