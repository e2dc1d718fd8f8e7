"""Per-unit reuse: a stale stage recomputes only the units of work whose inputs changed.

Many stages are a set of independent units (``pretrain``: one training run per suite x method
x seed). When such a stage reruns because, say, ``train.seeds`` went from ``[0]`` to
``[0, 1, 2]``, the units of seed 0 have not changed and need not run again. A stage declares
each unit through :meth:`StageContext.reuse <bcnav_pipeline.pipeline.context.StageContext.reuse>`;
the :class:`UnitLedger` here keeps the books:

* a unit's *digest* hashes its key, the stage's code version and the fingerprint the stage gives
  (what the unit's result depends on: params, input content hashes);
* a successful run stores, in ``stages/<stage>/fingerprint.json`` under ``"units"``, each
  unit's digest and the content hash of each of its outputs;
* the next run reuses a unit when its digest is unchanged and its outputs in the project still
  have the stored content: they are carried (hard links, else copies) into the run's temporary
  output area, so the atomic swap and the keep-everything-on-failure rule hold as for outputs
  the run computed.

A stage with one unit per seed, say::

    shared = ctx.params_slice(exclude=["train.seeds"])        # keys that only enumerate units
    for seed in ctx.params.train.seeds:
        rel = f"stages/mystage/seed-{seed}"                   # a declared output, or inside one
        fingerprint = {"params": shared, "inputs": {src: ctx.input_hash(src) for src in sources(seed)}}
        if not ctx.reuse(f"seed-{seed}", fingerprint, [rel]):
            compute(seed, into=ctx.output_path(rel))

A reused unit's outputs are readable at ``ctx.output_path(rel)`` like computed ones, so a stage
whose declared output is one table over all units (``trials.parquet``) can keep one part file
per unit inside a declared output folder and build the table from all parts at the end.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from bcnav_pipeline.pipeline.fingerprint import hash_json, hash_path
from bcnav_pipeline.pipeline.outputs import carry, staged_path
from bcnav_pipeline.pipeline.stage import StageError

log = logging.getLogger(__name__)


class UnitLedger:
    """The units of one run: which were reused, which computed, their digests and outputs.

    ``previous`` is the ``"units"`` mapping of the last successful run's fingerprint (empty:
    nothing to reuse)."""

    def __init__(self, stage: str, code_version: str, previous: Mapping[str, Any],
                 parent: tuple[Path, Mapping[str, Any]] | None = None) -> None:
        self.stage = stage
        self.code_version = code_version
        self.previous = dict(previous)
        self.parent = (parent[0], dict(parent[1] or {})) if parent else None
        self._units: dict[str, dict[str, Any]] = {}

    def digest(self, unit_key: str, unit_fingerprint: Mapping[str, Any]) -> str:
        return hash_json({"key": unit_key, "code": self.code_version, "fingerprint": unit_fingerprint})

    def reuse(
        self,
        unit_key: str,
        unit_fingerprint: Mapping[str, Any],
        outputs: Sequence[str],
        root: Path,
        tmp_root: Path,
    ) -> bool:
        """Carry the unit's outputs from ``root`` into ``tmp_root`` if it is unchanged; record it."""
        if unit_key in self._units:
            raise StageError(f"stage {self.stage}: unit {unit_key!r} declared twice")
        digest = self.digest(unit_key, unit_fingerprint)
        outputs = list(outputs)
        sources = [(root, self.previous)] + ([self.parent] if self.parent else [])
        reusable, stored_outputs = False, {}
        for source_root, previous in sources:
            stored = previous.get(unit_key) or {}
            stored_outputs = stored.get("outputs") or {}
            if stored.get("digest") != digest or list(stored_outputs) != outputs:
                continue
            current = {rel: hash_path(source_root / rel) for rel in outputs}
            if current == stored_outputs:
                reusable = True
                break
            log.info("%s: unit %s changed on disk in %s since its run", self.stage, unit_key, source_root)
        if reusable:
            for rel in outputs:
                dest = staged_path(tmp_root, rel)
                if dest.exists():
                    raise StageError(f"stage {self.stage}: unit {unit_key!r} output {rel} is already written")
                carry(source_root / rel, dest)
            self._units[unit_key] = {"digest": digest, "outputs": stored_outputs, "reused": True}
        else:
            self._units[unit_key] = {"digest": digest, "outputs": outputs, "reused": False}
        return reusable

    def close(self, tmp_root: Path) -> dict[str, dict[str, Any]]:
        """The ``"units"`` record of the finished run: hashes the computed units' outputs (in
        the temporary area, before the swap) and checks that every one was written."""
        record: dict[str, dict[str, Any]] = {}
        for key, unit in self._units.items():
            outputs = unit["outputs"]
            if not unit["reused"]:
                missing = [rel for rel in outputs if not staged_path(tmp_root, rel).exists()]
                if missing:
                    raise StageError(f"stage {self.stage}: unit {key!r} did not write {', '.join(missing)}")
                outputs = {rel: hash_path(staged_path(tmp_root, rel)) for rel in outputs}
            record[key] = {"digest": unit["digest"], "outputs": outputs}
        return record

    def summary(self) -> dict[str, list[str]]:
        """Unit keys by what happened to them (for ``run.json``)."""
        return {
            "reused": [k for k, u in self._units.items() if u["reused"]],
            "computed": [k for k, u in self._units.items() if not u["reused"]],
        }
