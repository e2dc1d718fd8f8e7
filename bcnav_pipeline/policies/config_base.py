"""Base of every method's configuration: a dataclass that round-trips through JSON.

Like robomimic's ``lock_keys``, :meth:`PolicyConfig.from_dict` rejects a misspelt or unknown key
instead of silently ignoring it, so a checkpoint written by another method or version fails
loudly.
"""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar, Self, TypeVar

T = TypeVar("T", bound="PolicyConfig")


class PolicyConfigError(ValueError):
    """A method configuration that does not match its schema."""


@dataclasses.dataclass
class PolicyConfig:
    """Fields shared by every method; subclasses add their own (each documented)."""

    method: ClassVar[str] = ""

    def frames_stacked(self) -> int | None:
        """Consecutive frames (the current one first) that one model input stacks, or ``None``
        for a model that reads the current frame only."""
        return None

    def to_dict(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Self:
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(data) - names)
        if unknown:
            raise PolicyConfigError(
                f"{cls.__name__}: unknown key(s) {unknown}; expected a subset of {sorted(names)}"
            )
        values = {k: (tuple(v) if isinstance(v, list) else v) for k, v in data.items()}
        return cls(**values)
