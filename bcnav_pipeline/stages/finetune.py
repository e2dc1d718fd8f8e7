"""Stage ``finetune``: the human update (paper §3.4.2), plus the ``bc_human_only`` ablation.

Each pretrained method starts from ``stages/pretrain/<suite>/<method>/seed-<k>/`` and trains on
``datasets/<suite>/human_train`` (bc) or ``human_raw`` (baselines); ``bc_human_only`` trains the
bc model from scratch on ``human_train`` with the same schedule ->
``stages/finetune/<suite>/<method>/seed-<k>/``.
"""

from __future__ import annotations

from bcnav_pipeline.pipeline import Stage, StageContext, StageInputError
from bcnav_pipeline.training.phases import phase_inputs, phase_outputs
from bcnav_pipeline.training.stage_run import PhaseInputError, run_phase

PHASE = "finetune"


def run(ctx: StageContext) -> None:
    """Fine-tune every method on human data, for each suite and seed."""
    try:
        run_phase(ctx, PHASE)
    except PhaseInputError as exc:
        raise StageInputError(str(exc)) from None


STAGE = Stage(
    name="finetune",
    # train.workers and train.checkpoint_every_epochs do not change any result: not part of it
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
