"""Stage ``pretrain``: every pretrained method on the planner demonstrations (paper §3.4.1).

``bc`` trains on ``datasets/<suite>/planner_train`` (decision samples), the end-to-end baselines
on ``datasets/<suite>/planner_raw`` (control frames) ->
``stages/pretrain/<suite>/<method>/seed-<k>/`` (checkpoint + ``log.csv``).
"""

from __future__ import annotations

from bcnav_pipeline.pipeline import Stage, StageContext, StageInputError
from bcnav_pipeline.training.phases import phase_inputs, phase_outputs
from bcnav_pipeline.training.stage_run import PhaseInputError, run_phase

PHASE = "pretrain"


def run(ctx: StageContext) -> None:
    """Pretrain every method on planner data, for each suite and seed."""
    try:
        run_phase(ctx, PHASE)
    except PhaseInputError as exc:
        raise StageInputError(str(exc)) from None


STAGE = Stage(
    name="pretrain",
    # train.workers and train.checkpoint_every_epochs do not change any result: not part of it
    params=(
        "suites",
        "train.methods",
        "train.seeds",
        "train.pretrain",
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
