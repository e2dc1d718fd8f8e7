"""Finding and parsing world files (YAML). Built-in worlds live in ``worlds/builtin/``;
``BCNAV_WORLDS_PATH`` (os.pathsep-separated folders) adds user worlds, which win on a name clash."""

from __future__ import annotations

import functools
import os
from pathlib import Path

import yaml
from pydantic import ValidationError

from bcnav_pipeline.worlds.model import World, WorldFileError

BUILTIN_DIR = Path(__file__).parent / "builtin"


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


def load_world_file(path: Path) -> World:
    """Parse one world file; any problem raises WorldFileError naming the file and the field."""
    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except FileNotFoundError as exc:
        raise WorldFileError(f"{path}: world file not found") from exc
    except yaml.YAMLError as exc:
        raise WorldFileError(f"{path}: not valid YAML: {exc}") from exc
    if not isinstance(raw, dict):
        raise WorldFileError(f"{path}: expected a mapping at the top level")
    raw.setdefault("name", path.stem)
    try:
        world = World.model_validate(raw)
    except ValidationError as exc:
        first = exc.errors()[0]
        field = ".".join(str(p) for p in first["loc"]) or "<world>"
        raise WorldFileError(f"{path}: field {field}: {first['msg']}") from exc
    if world.name != path.stem:
        raise WorldFileError(f"{path}: field name: {world.name!r} differs from the file name")
    return world


@functools.lru_cache(maxsize=None)
def _load_cached(path: str, mtime_ns: int) -> World:
    return load_world_file(Path(path))


def load_world(name: str) -> World:
    """Load a world by name; an unknown name raises WorldFileError listing the known ones."""
    files = world_files()
    if name not in files:
        raise WorldFileError(f"unknown world {name!r}; known worlds: {', '.join(sorted(files))}")
    path = files[name]
    return _load_cached(str(path), path.stat().st_mtime_ns)
