"""Stage ``finetune``: the human update (paper §3.4.2), plus the ``bc_human_only`` ablation.

Each pretrained method starts from ``stages/pretrain/<suite>/<method>/seed-<k>/`` and trains on
``datasets/<suite>/human_train`` (bc, bc_separate) or ``human_raw`` (baselines);
``bc_human_only`` trains the bc model from scratch on ``human_train`` with the same schedule ->
``stages/finetune/<suite>/<method>/seed-<k>/``.
"""

from __future__ import annotations

from bcnav_pipeline.pipeline import Stage, StageContext, StageInputError
from bcnav_pipeline.training.plan import phase_inputs, phase_outputs
from bcnav_pipeline.training.run_phase import INPUT_ERRORS, run_phase

PHASE = "finetune"


def run(ctx: StageContext) -> None:
    """Fine-tune every method on human data, for each suite and seed."""
    try:
        run_phase(ctx, PHASE)
    except INPUT_ERRORS as exc:
        raise StageInputError(f"{PHASE}: {exc}") from exc


STAGE = Stage(
    name="finetune",
    # no result depends on train.workers, train.checkpoint_every_epochs or parallel: left out
    params=(
        "suites",
        "train.methods",
        "train.seeds",
        "train.finetune",
        "train.num_threads",
        "features",
        "actions",
        "sim.lidar",
        "sim.robot",
    ),
    inputs=lambda p: phase_inputs(p, PHASE),
    outputs=lambda p: phase_outputs(p, PHASE),
    run=run,
)
