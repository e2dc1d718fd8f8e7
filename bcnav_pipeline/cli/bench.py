"""``bcnav bench <name>``: run a benchmark from ``bcnav_pipeline.benchmarks`` (prints figures)."""

from __future__ import annotations

import importlib
import pkgutil

import typer

from bcnav_pipeline.cli._common import fail

app = typer.Typer(help="Benchmarks: print measured figures, assert nothing.")


def _available() -> list[str]:
    from bcnav_pipeline import benchmarks

    return sorted(m.name for m in pkgutil.iter_modules(benchmarks.__path__) if not m.name.startswith("_"))


@app.callback(invoke_without_command=True, context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def bench(
    ctx: typer.Context,
    name: str = typer.Argument(None, help="Benchmark to run; omit to list them."),
) -> None:
    """Run benchmark NAME; extra arguments go to the benchmark (try NAME --help)."""
    available = _available()
    if name is None:
        typer.echo("benchmarks: " + ", ".join(available))
        return
    if name not in available:
        fail(f"unknown benchmark {name!r}; available: {', '.join(available)}", 2)
    module = importlib.import_module(f"bcnav_pipeline.benchmarks.{name}")
    code = module.main(list(ctx.args))
    raise typer.Exit(code or 0)
