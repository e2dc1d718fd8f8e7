"""``bcnav params``: show or check the effective parameters."""

from __future__ import annotations

from pathlib import Path

import typer
import yaml

from bcnav_pipeline.cli._common import ParamsOption, RootOption, SetOption, handle_errors

app = typer.Typer(help="Show or check the effective parameters.", no_args_is_help=True)


@app.command("show")
@handle_errors
def show(
    key: str = typer.Argument(None, help="Dotted key to show (default: everything)."),
    root: Path | None = RootOption,
    params: list[Path] | None = ParamsOption,
    sets: list[str] | None = SetOption,
) -> None:
    """Print the effective parameters (params.yaml + --params layers + -S) as YAML."""
    from bcnav_pipeline.config import ParamsError, get_dotted, load_params
    from bcnav_pipeline.project import find_root, params_files

    files = params_files((root or find_root()).resolve(), params or [])
    data = load_params(files, sets or []).model_dump(mode="json")
    if key:
        try:
            data = {key: get_dotted(data, key)}
        except KeyError:
            raise ParamsError(f"unknown key {key!r}") from None
    typer.echo(yaml.safe_dump(data, sort_keys=False).rstrip())


@app.command("check")
@handle_errors
def check(
    root: Path | None = RootOption,
    params: list[Path] | None = ParamsOption,
    sets: list[str] | None = SetOption,
) -> None:
    """Validate the parameters; exit 2 naming the key and the file when one is wrong."""
    from bcnav_pipeline.config import load_params
    from bcnav_pipeline.project import find_root, params_files

    files = params_files((root or find_root()).resolve(), params or [])
    load_params(files, sets or [])
    typer.echo(f"params OK ({', '.join(str(f) for f in files) or 'schema defaults'})")
