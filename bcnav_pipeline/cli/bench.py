"""``bcnav bench <name>``: run a benchmark from ``bcnav_pipeline.benchmarks`` (prints figures)."""

from __future__ import annotations

import importlib

import typer

from bcnav_pipeline.cli._common import fail


def _available() -> list[str]:
    from bcnav_pipeline.benchmarks import BENCHMARKS

    return sorted(BENCHMARKS)


CONTEXT_SETTINGS = {"allow_extra_args": True, "ignore_unknown_options": True, "help_option_names": []}


def bench(
    ctx: typer.Context,
    name: str = typer.Argument(None, help="Benchmark to run; omit to list them."),
) -> None:
    """Run benchmark NAME (prints figures, asserts nothing); extra arguments go to it, e.g.
    `bcnav bench sim --help`."""
    available = _available()
    if name in (None, "--help", "-h"):
        if name:
            typer.echo(ctx.get_help())
        typer.echo("benchmarks: " + ", ".join(available))
        return
    if name not in available:
        fail(f"unknown benchmark {name!r}; available: {', '.join(available)}", 2)
    module = importlib.import_module(f"bcnav_pipeline.benchmarks.{name}")
    code = module.main(list(ctx.args))
    raise typer.Exit(code or 0)
