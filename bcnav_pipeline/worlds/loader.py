"""Finding, parsing and validating world files (YAML). Built-in worlds live in
``worlds/builtin/``; ``BCNAV_WORLDS_PATH`` (os.pathsep-separated folders) adds user worlds,
which win on a name clash.

Every world is validated when it is loaded: its shape and numbers by the model (no NaN or inf,
no duplicate obstacle or task names, no degenerate sizes), then its sense for a robot footprint
(:mod:`bcnav_pipeline.worlds.validation`). The footprint is the caller's ``robot``
(``params.sim.robot``), else the default :class:`~bcnav_pipeline.config.RobotParams` (the Husky,
0.99 x 0.67 m).
"""

from __future__ import annotations

import functools
import os
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from bcnav_pipeline.config import RobotParams
from bcnav_pipeline.worlds.model import World, WorldFileError
from bcnav_pipeline.worlds.validation import world_problems

BUILTIN_DIR = Path(__file__).parent / "builtin"
_YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)  # libyaml when built with it


def _search_dirs() -> list[Path]:
    extra = [Path(p) for p in os.environ.get("BCNAV_WORLDS_PATH", "").split(os.pathsep) if p]
    return [BUILTIN_DIR, *extra]


def world_files() -> dict[str, Path]:
    """World name (file stem) -> file, later folders overriding earlier ones."""
    found: dict[str, Path] = {}
    for folder in _search_dirs():
        if folder.is_dir():
            for path in sorted(folder.glob("*.yaml")):
                found[path.stem] = path
    return found


def list_worlds() -> list[str]:
    return sorted(world_files())


def _duplicate_key(node: yaml.Node | None, where: str = "") -> str:
    """The first mapping key repeated in the YAML tree below ``node``, described ('' if none).
    (PyYAML keeps the last of two equal keys without a word.)"""
    if isinstance(node, yaml.MappingNode):
        first_line: dict[Any, int] = {}
        for key_node, value_node in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else None
            line = key_node.start_mark.line + 1
            if key is not None and key in first_line:
                lines = f"lines {first_line[key]} and {line}"
                if where == "tasks":
                    return f"task {key!r}: duplicate task name ({lines})"
                return f"{f'field {where}: ' if where else ''}duplicate key {key!r} ({lines})"
            first_line.setdefault(key, line)
            found = _duplicate_key(value_node, f"{where}.{key}" if where else str(key))
            if found:
                return found
    elif isinstance(node, yaml.SequenceNode):
        for index, item in enumerate(node.value):
            found = _duplicate_key(item, f"{where}.{index}")
            if found:
                return found
    return ""


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """A YAML error on one line, with its position."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None)
    if problem and mark is not None:
        return f"{problem} (line {mark.line + 1}, column {mark.column + 1})"
    return " ".join(str(exc).split())


def _read_mapping(path: Path) -> dict[str, Any]:
    try:
        text = path.read_text()
    except FileNotFoundError as exc:
        raise WorldFileError(f"{path}: world file not found") from exc
    loader = _YAML_LOADER(text)
    try:
        node = loader.get_single_node()
        duplicate = _duplicate_key(node)
        if duplicate:
            raise WorldFileError(f"{path}: {duplicate}")
        raw = loader.construct_document(node) if node is not None else None
    except yaml.YAMLError as exc:
        raise WorldFileError(f"{path}: not valid YAML: {_yaml_problem(exc)}") from exc
    finally:
        loader.dispose()
    if not isinstance(raw, dict):
        raise WorldFileError(f"{path}: expected a mapping at the top level")
    return raw


def _describe_error(error: Any, raw: dict[str, Any]) -> str:
    """One pydantic error as 'obstacle NAME: field LOC: problem', naming the obstacle when the
    file gives it a name."""
    loc = error["loc"]
    message = str(error["msg"]).removeprefix("Value error, ")
    field = ".".join(str(p) for p in loc)
    if not field:
        return message
    described = f"field {field}: {message}"
    if len(loc) >= 2 and loc[0] == "obstacles" and isinstance(loc[1], int):
        obstacles = raw.get("obstacles")
        item = obstacles[loc[1]] if isinstance(obstacles, list) and loc[1] < len(obstacles) else None
        name = item.get("name") if isinstance(item, dict) else None
        if isinstance(name, str) and f"obstacle {name!r}" not in message:
            return f"obstacle {name!r}: {described}"
    return described


def load_world_file(path: Path, robot: RobotParams | None = None) -> World:
    """Parse and validate one world file (see the module docstring) for ``robot``'s footprint
    (default: the default RobotParams). Any problem raises WorldFileError, one line naming the
    file, the task, obstacle or spawn region, and the problem."""
    path = Path(path)
    raw = _read_mapping(path)
    raw.setdefault("name", path.stem)
    try:
        world = World.model_validate(raw)
    except ValidationError as exc:
        raise WorldFileError(f"{path}: {_describe_error(exc.errors()[0], raw)}") from exc
    if world.name != path.stem:
        raise WorldFileError(f"{path}: field name: {world.name!r} differs from the file name")
    robot = robot if robot is not None else RobotParams()
    problems = world_problems(world, robot.length_m, robot.width_m)
    if problems:
        more = f" (and {len(problems) - 1} more)" if len(problems) > 1 else ""
        raise WorldFileError(f"{path}: {problems[0]}{more}")
    return world


@functools.lru_cache(maxsize=None)
def _load_cached(path: str, mtime_ns: int, length_m: float, width_m: float) -> World:
    return load_world_file(Path(path), RobotParams(length_m=length_m, width_m=width_m))


def load_world(name: str, robot: RobotParams | None = None) -> World:
    """Load and validate a world by name for ``robot``'s footprint (default: the default
    RobotParams), cached per file version and footprint; an unknown name raises WorldFileError
    listing the known ones."""
    files = world_files()
    if name not in files:
        raise WorldFileError(f"unknown world {name!r}; known worlds: {', '.join(sorted(files))}")
    path = files[name]
    robot = robot if robot is not None else RobotParams()
    return _load_cached(str(path), path.stat().st_mtime_ns, robot.length_m, robot.width_m)
