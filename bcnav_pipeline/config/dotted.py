"""Dotted keys (``train.pretrain.epochs``) into nested params data."""

from __future__ import annotations

from typing import Any


def get_dotted(data: dict[str, Any], key: str) -> Any:
    """The value at dotted ``key`` of nested ``data`` (``KeyError`` when absent)."""
    node: Any = data
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise KeyError(key)
        node = node[part]
    return node


def set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    parts = key.split(".")
    node = data
    for part in parts[:-1]:
        child = node.get(part)
        if not isinstance(child, dict):
            child = {}
            node[part] = child
        node = child
    node[parts[-1]] = value
