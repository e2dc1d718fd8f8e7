"""Opening a project from the command line: locating its root, layering its params files,
loading the built-in stages (:mod:`bcnav_pipeline.stages`) into a
:class:`~bcnav_pipeline.pipeline.Project`."""

from __future__ import annotations

import os
from pathlib import Path

from bcnav_pipeline.config import load_params
from bcnav_pipeline.pipeline import Project, Registry
from bcnav_pipeline.stages import default_registry

ROOT_ENV = "BCNAV_ROOT"
PARAMS_ENV = "BCNAV_PARAMS"
PARAMS_FILE = "params.yaml"


def find_root(start: Path | None = None) -> Path:
    """``BCNAV_ROOT``, else the nearest folder holding params.yaml at or above ``start``,
    else ``start`` (the cwd)."""
    if os.environ.get(ROOT_ENV):
        return Path(os.environ[ROOT_ENV]).resolve()
    here = (start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / PARAMS_FILE).is_file():
            return folder
    return here


def params_files(root: Path, extra: list[Path] | tuple[Path, ...] = ()) -> list[Path]:
    """params.yaml, then the layers in ``BCNAV_PARAMS`` (os.pathsep-separated), then ``extra``."""
    files = []
    if (root / PARAMS_FILE).is_file():
        files.append(root / PARAMS_FILE)
    files += [Path(p) for p in os.environ.get(PARAMS_ENV, "").split(os.pathsep) if p]
    files += [Path(p) for p in extra]
    return files


def open_project(
    root: Path | None = None,
    extra_params: list[Path] | tuple[Path, ...] = (),
    overrides: list[str] | tuple[str, ...] = (),
    registry: Registry | None = None,
) -> Project:
    """Validate params (raising ParamsError before anything runs) and build the Project."""
    root = (root or find_root()).resolve()
    files = params_files(root, extra_params)
    params = load_params(files, overrides)
    return Project(
        root=root,
        params=params,
        registry=registry if registry is not None else default_registry(),
        params_files=tuple(files),
    )
