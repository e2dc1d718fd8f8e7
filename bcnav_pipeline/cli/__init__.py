"""The ``bcnav`` command line. Exit codes: 0 success, 2 bad usage or bad input, 1 internal failure.

Sub-command groups live in their own modules (``stage``, ``dvc``, ``study``, ``world``, ``dataset``,
``demos``, ``bench``); each defines a ``typer.Typer`` named ``app``.
"""

from __future__ import annotations

import importlib
import importlib.util

import typer

from bcnav_pipeline.cli._common import setup_logging

app = typer.Typer(
    name="bcnav",
    help="bcnav: behaviour cloning between the global and local planner - datasets, training, "
    "evaluation and the report, as cached stages.",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    add_completion=False,
)

SUBCOMMANDS = {
    "stage": "List, inspect and run the pipeline's stages.",
    "params": "Show or check the effective parameters.",
    "dvc": "Generate or check dvc.yaml.",
    "study": "The data-efficiency study (bcnav study demos).",
    "world": "List and draw the built-in worlds.",
    "dataset": "List, inspect, validate, export and push datasets.",
    "demos": "Record or import human demonstrations.",
    "bench": "Benchmarks (print figures).",
}

for _name, _help in SUBCOMMANDS.items():
    _module = f"bcnav_pipeline.cli.{_name}"
    if importlib.util.find_spec(_module) is None:
        continue
    _loaded = importlib.import_module(_module)
    if hasattr(_loaded, "app"):
        app.add_typer(_loaded.app, name=_name, help=_help)
    else:  # a single command that passes unknown options through (bench)
        app.command(_name, help=_help, context_settings=_loaded.CONTEXT_SETTINGS)(getattr(_loaded, _name))


@app.callback()
def main(verbose: bool = typer.Option(False, "-v", "--verbose", help="Debug logging and tracebacks.")) -> None:
    """bcnav command line."""
    setup_logging(verbose)


def run() -> None:
    app()
