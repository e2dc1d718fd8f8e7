"""Loading params: layered files and ``-S`` overrides, validated, with the origin of every key
kept for error messages."""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from bcnav_pipeline.config.base import ParamsError
from bcnav_pipeline.config.dotted import set_dotted
from bcnav_pipeline.config.params import Params


def _flatten(data: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(data, dict) or not data:
        return {prefix: data} if prefix else {}
    out: dict[str, Any] = {}
    for key, value in data.items():
        path = f"{prefix}.{key}" if prefix else str(key)
        if isinstance(value, dict) and value:
            out.update(_flatten(value, path))
        out[path] = value
    return out


def _deep_merge(base: dict[str, Any], layer: dict[str, Any]) -> dict[str, Any]:
    merged = copy.deepcopy(base)
    for key, value in layer.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _deep_merge(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _read_yaml_mapping(path: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(path.read_text())
    except FileNotFoundError as exc:
        raise ParamsError(f"{path}: params file not found") from exc
    except yaml.YAMLError as exc:
        raise ParamsError(f"{path}: not valid YAML: {exc}") from exc
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ParamsError(f"{path}: expected a mapping of parameters at the top level")
    return data


def parse_override(text: str) -> tuple[str, Any]:
    """``key.path=value`` with the value parsed as YAML (``3``, ``0.5``, ``[0, 1]``, ``ray``)."""
    if "=" not in text:
        raise ParamsError(f"-S {text!r}: expected key.path=value")
    key, raw = text.split("=", 1)
    key = key.strip()
    if not key or any(not part for part in key.split(".")):
        raise ParamsError(f"-S {text!r}: empty key")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError as exc:
        raise ParamsError(f"-S {text!r}: value is not valid YAML: {exc}") from exc
    return key, value


def load_params(
    files: list[Path] | tuple[Path, ...],
    overrides: list[str] | tuple[str, ...] = (),
) -> Params:
    """Load ``files`` in order (later layers win), apply ``-S`` overrides and validate.

    Raises :class:`ParamsError` naming the key and its origin (a file or ``-S``).
    """
    merged: dict[str, Any] = {}
    origin: dict[str, str] = {}
    for path in files:
        layer = _read_yaml_mapping(Path(path))
        for key in _flatten(layer):
            origin[key] = str(path)
        merged = _deep_merge(merged, layer)
    for text in overrides:
        key, value = parse_override(text)
        set_dotted(merged, key, value)
        origin[key] = f"-S {text}"
        for sub in _flatten(value, key):
            origin[sub] = f"-S {text}"
    try:
        params = Params.model_validate(merged)
    except ValidationError as exc:
        messages = []
        for error in exc.errors():
            key = ".".join(str(p) for p in error["loc"])
            source = _origin_of(key, origin, files)
            if error["type"] == "extra_forbidden":
                messages.append(f"{source}: unknown key {key!r}")
            else:
                messages.append(f"{source}: key {key!r}: {error['msg']}")
        raise ParamsError("; ".join(messages)) from None
    _check_suite_worlds(params, origin, files)
    return params


def _check_suite_worlds(
    params: Params, origin: dict[str, str], files: list[Path] | tuple[Path, ...]
) -> None:
    """Every suite's worlds exist (built-in or on BCNAV_WORLDS_PATH) and load, validated for
    the configured robot, so a bad world stops the run before any stage starts."""
    from bcnav_pipeline.worlds.loader import load_world  # numpy: not for every `import config`
    from bcnav_pipeline.worlds.model import WorldFileError

    messages = []
    for suite_name, suite in params.suites.items():
        for field in ("train_world", "test_world"):
            key = f"suites.{suite_name}.{field}"
            try:
                load_world(getattr(suite, field), robot=params.sim.robot)
            except WorldFileError as exc:
                messages.append(f"{_origin_of(key, origin, files)}: key {key!r}: {exc}")
    if messages:
        raise ParamsError("; ".join(dict.fromkeys(messages)))


def _origin_of(key: str, origin: dict[str, str], files: list[Path] | tuple[Path, ...]) -> str:
    probe = key
    while probe:
        if probe in origin:
            return origin[probe]
        probe = probe.rpartition(".")[0]
    return str(files[0]) if files else "<defaults>"


def default_params_yaml() -> str:
    """The defaults of the schema as YAML (what ``params.yaml`` starts as)."""
    return yaml.safe_dump(Params().model_dump(mode="json"), sort_keys=False)
