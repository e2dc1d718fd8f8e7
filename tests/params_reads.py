"""Which params code reads: every attribute read of a params section, as a dotted key.

While :func:`recording` is active, a read of a field of a :class:`Section` (``params.sim.lidar``)
records its dotted key in ``fields``, a ``model_dump`` of a section records the section's key in
``whole``, and ``Params.slice(keys)`` records ``keys`` in ``whole``. Sections built during the
recording (a job rebuilding its ``Params`` from JSON) are placed by their class: every path
where ``params`` holds a section of that class.
"""

from __future__ import annotations

import contextlib
import dataclasses
from collections import defaultdict
from collections.abc import Iterator

from bcnav_pipeline.config import Params
from bcnav_pipeline.config.base import Section

DUMPS = ("model_dump", "model_dump_json")


def _section_paths(params: Params) -> tuple[dict[int, str], dict[type, set[str]]]:
    by_id: dict[int, str] = {}
    by_class: dict[type, set[str]] = defaultdict(set)

    def walk(node, path: str) -> None:
        if isinstance(node, Section):
            by_id[id(node)] = path
            by_class[type(node)].add(path)
            for name in type(node).model_fields:
                walk(object.__getattribute__(node, name), f"{path}.{name}" if path else name)
        elif isinstance(node, dict):
            for key, value in node.items():
                walk(value, f"{path}.{key}")

    walk(params, "")
    return by_id, by_class


@dataclasses.dataclass
class Reads:
    """Dotted keys read: ``fields`` one attribute at a time, ``whole`` with all beneath them
    (``""`` is the whole params)."""

    fields: set[str] = dataclasses.field(default_factory=set)
    whole: set[str] = dataclasses.field(default_factory=set)

    def outside(self, declared: tuple[str, ...] | list[str]) -> list[str]:
        """The keys read that ``declared`` does not cover: a field read is covered by a declared
        key at or above it, or as a section on the way to one (``sim`` to reach ``sim.lidar``);
        a whole read only by a declared key at or above it."""
        def at_or_above(key: str) -> bool:
            return any(key == d or key.startswith(d + ".") for d in declared)

        def on_the_way(key: str) -> bool:
            return any(d.startswith(key + ".") for d in declared)

        return sorted({k for k in self.fields if not (at_or_above(k) or on_the_way(k))}
                      | {k or "<all params>" for k in self.whole if not at_or_above(k)})


@contextlib.contextmanager
def recording(params: Params) -> Iterator[Reads]:
    """Record the keys read from ``params`` (or from sections rebuilt from it) until exit."""
    by_id, by_class = _section_paths(params)
    reads = Reads()
    quiet = [0]
    get = Section.__getattribute__
    slice_ = Params.slice

    def paths_of(section: Section) -> set[str]:
        path = by_id.get(id(section))
        return {path} if path is not None else by_class.get(type(section), {f"?{type(section).__name__}"})

    def recording_get(self, name: str):
        if not quiet[0] and not name.startswith("_"):
            if name in type(self).model_fields:
                reads.fields.update(f"{p}.{name}" if p else name for p in paths_of(self))
            elif name in DUMPS:
                reads.whole.update(paths_of(self))
        return get(self, name)

    def recording_slice(self, keys):
        reads.whole.update(keys)
        quiet[0] += 1
        try:
            return slice_(self, keys)
        finally:
            quiet[0] -= 1

    own_get = "__getattribute__" in vars(Section)
    Section.__getattribute__ = recording_get
    Params.slice = recording_slice
    try:
        yield reads
    finally:
        if own_get:
            Section.__getattribute__ = get
        else:
            del Section.__getattribute__
        Params.slice = slice_
