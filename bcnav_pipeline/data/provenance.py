"""Provenance facts a stage stores with the datasets it writes (``meta/bcnav.json``).

Example, inside a stage's ``run(ctx)``::

    write_dataset(ctx.output_path(rel), repo_id, fps, features, episodes,
                  provenance=stage_provenance(ctx, suite="simple"))
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from bcnav_pipeline.pipeline import StageContext


def stage_provenance(ctx: StageContext, **facts: Any) -> dict[str, Any]:
    """Stage name, its params slice, the git SHA (and dirty flag) plus any JSON-able ``facts``."""
    from bcnav_pipeline.pipeline import git_dirty, git_sha

    return {
        "stage": ctx.stage.name,
        "params": ctx.params.slice(ctx.stage.params),
        "git_sha": git_sha(ctx.root),
        "git_dirty": git_dirty(ctx.root),
        **facts,
    }
