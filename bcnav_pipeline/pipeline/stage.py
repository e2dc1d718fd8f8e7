"""A stage (what it reads, writes and depends on) and the errors the pipeline raises."""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from bcnav_pipeline.config import Params

if TYPE_CHECKING:
    from bcnav_pipeline.pipeline.context import StageContext


class StageInputError(Exception):
    """Bad input to a stage (a corrupt file, a missing field): the CLI exits 2 with the message."""


class StageError(Exception):
    """A stage failed for a reason inside the pipeline (the CLI exits 1)."""


class UnknownStageError(KeyError):
    """A stage name that is not registered."""

    def __str__(self) -> str:
        return str(self.args[0])


class StageModuleError(Exception):
    """A stage module that cannot be imported or defines no stage (the CLI exits 2)."""


PathsFn = Callable[[Params], list[str]]


def _no_paths(params: Params) -> list[str]:
    return []


@dataclasses.dataclass(frozen=True)
class Stage:
    """One step of the pipeline. ``run`` is a thin wrapper over library code.

    Attributes:
        name: the stage's name (``bcnav stage run <name>``).
        run: called with a :class:`~bcnav_pipeline.pipeline.context.StageContext`.
        params: dotted params keys whose values are part of the fingerprint.
        inputs: project-relative paths the stage reads, given the params.
        optional_inputs: paths the stage reads when they exist (what a command outside the
            pipeline may have written, e.g. the data-efficiency study's results): their
            content is part of the fingerprint (a missing one hashes as absent), but they are
            not DVC dependencies (DVC requires its deps to exist) and no stage produces them.
        outputs: project-relative paths the stage writes, given the params.
        metrics: outputs that are DVC metrics files.
        description: one line for listings (default: first line of ``run``'s docstring).
        version: bump to invalidate every cached output of the stage by hand.

    The code version is not declared: it is computed from what ``run``'s module imports
    (:mod:`bcnav_pipeline.pipeline.imports`).
    """

    name: str
    run: Callable[[StageContext], None]
    params: tuple[str, ...] = ()
    inputs: PathsFn = _no_paths
    outputs: PathsFn = _no_paths
    optional_inputs: PathsFn = _no_paths
    metrics: tuple[str, ...] = ()
    description: str = ""
    version: int = 1

    @property
    def module(self) -> str:
        return self.run.__module__

    def summary(self) -> str:
        """The description, else the first line of ``run``'s docstring."""
        doc_lines = (self.run.__doc__ or "").strip().splitlines()
        return self.description or (doc_lines[0] if doc_lines else "")


def path_covers(output: str, input_path: str) -> bool:
    """True when one of the two project-relative paths is the other or a folder holding it."""
    return path_within(input_path, output) or path_within(output, input_path)


def path_within(path: str, declared: str) -> bool:
    """True when ``path`` is ``declared`` or lies inside the folder ``declared``."""
    path, declared = _normal(path), _normal(declared)
    return path == declared or path.startswith(declared + "/")


@functools.lru_cache(maxsize=8192)
def _normal(path: str) -> str:
    return Path(path).as_posix()
