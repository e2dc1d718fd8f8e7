"""What every CLI command shares: error-to-exit-code mapping, logging, progress, project."""

from __future__ import annotations

import contextlib
import functools
import logging
import os
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any, TypeVar

import typer

log = logging.getLogger("bcnav")

EXIT_OK, EXIT_FAILURE, EXIT_BAD_INPUT = 0, 1, 2

F = TypeVar("F", bound=Callable[..., Any])

RootOption = typer.Option(
    None, "--root", help="Project root (default: BCNAV_ROOT, else the nearest folder with params.yaml)."
)
ParamsOption = typer.Option(
    None, "--params", help="Params file layered over params.yaml (repeatable; later wins)."
)
SetOption = typer.Option(
    None, "-S", "--set", help="Override one value: key.path=value (YAML value; repeatable)."
)


def bad_input_errors() -> tuple[type[BaseException], ...]:
    """Exceptions that mean the user's input is wrong (exit 2), not that bcnav is broken."""
    from bcnav_pipeline.config import ParamsError
    from bcnav_pipeline.parallel import ExecutorError
    from bcnav_pipeline.pipeline import StageInputError, StageModuleError, UnknownStageError
    from bcnav_pipeline.worlds.model import WorldFileError

    return (ParamsError, StageInputError, StageModuleError, UnknownStageError, WorldFileError,
            FileNotFoundError, ExecutorError)


def interactive() -> bool:
    """Rich progress only on a terminal and never under CI."""
    return sys.stderr.isatty() and os.environ.get("CI", "").lower() not in ("true", "1")


def setup_logging(verbose: bool = False) -> None:
    level = logging.DEBUG if verbose else logging.INFO
    if interactive():
        from rich.logging import RichHandler

        handler: logging.Handler = RichHandler(show_path=False, rich_tracebacks=True)
        handler.setFormatter(logging.Formatter("%(message)s"))
    else:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
    root = logging.getLogger()
    root.handlers[:] = [handler]
    root.setLevel(logging.WARNING)
    logging.getLogger("bcnav").setLevel(level)
    logging.getLogger("bcnav_pipeline").setLevel(level)


def fail(message: str, code: int = EXIT_BAD_INPUT) -> None:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


def handle_errors(func: F) -> F:
    """Map bad input to exit 2 with one clear line and anything else to exit 1."""

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except typer.Exit:
            raise
        except bad_input_errors() as exc:
            fail(str(exc), EXIT_BAD_INPUT)
        except KeyboardInterrupt:
            fail("interrupted", 130)
        except Exception as exc:  # noqa: BLE001 - the CLI boundary
            log.debug("internal failure", exc_info=True)
            fail(f"{type(exc).__name__}: {exc} (run with -v for the traceback)", EXIT_FAILURE)

    return wrapper  # type: ignore[return-value]


@contextlib.contextmanager
def _rich_progress(description: str, total: int | None) -> Iterator[Any]:
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

    with Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        transient=True,
    ) as progress:
        task = progress.add_task(description, total=total)

        class _Bar:
            def advance(self, amount: int = 1) -> None:
                progress.advance(task, amount)

        yield _Bar()


def progress_factory() -> Callable[[str, int | None], Any]:
    from bcnav_pipeline.pipeline import log_progress

    return _rich_progress if interactive() else log_progress


def open_project_from_options(root: Path | None, params: list[Path] | None, sets: list[str] | None):
    from bcnav_pipeline.project import open_project

    return open_project(root=root, extra_params=params or [], overrides=sets or [])
