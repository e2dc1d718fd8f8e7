"""Provenance facts a stage stores with the datasets it writes (``meta/bcnav.json``).

Example, inside a stage's ``run(ctx)``::

    write_dataset(ctx.output_path(rel), repo_id, fps, features, episodes,
                  provenance=stage_provenance(ctx, suite="simple"))

Only facts the dataset's bytes are a function of belong here (the stage, its params, what it
was made from). Facts of the run (git SHA, wall-clock times, host) live in the stage's
``stages/<stage>/run.json``, which the dataset card and ``bcnav dataset info`` read beside it.
"""

from __future__ import annotations

from typing import Any, Protocol

from bcnav_pipeline.config import Params


class _StageFacts(Protocol):
    name: str
    params: tuple[str, ...]


class StageRun(Protocol):
    """What :func:`stage_provenance` reads from a stage context."""

    stage: _StageFacts
    params: Params


def stage_provenance(ctx: StageRun, **facts: Any) -> dict[str, Any]:
    """Stage name and its params slice, plus any JSON-able ``facts``."""
    return {
        "stage": ctx.stage.name,
        "params": ctx.params.slice(ctx.stage.params),
        **facts,
    }
