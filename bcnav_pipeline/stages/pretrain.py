"""Stage ``pretrain``: every pretrained method on the planner demonstrations (paper §3.4.1).

``bc`` trains on ``datasets/<suite>/planner_train`` (decision samples), the end-to-end baselines
on ``datasets/<suite>/planner_raw`` (control frames) ->
``stages/pretrain/<suite>/<method>/seed-<k>/`` (checkpoint + ``log.csv``).
"""

from __future__ import annotations

from bcnav_pipeline.pipeline import Stage, StageContext, StageInputError
from bcnav_pipeline.training.plan import phase_inputs, phase_outputs
from bcnav_pipeline.training.run_phase import INPUT_ERRORS, run_phase

PHASE = "pretrain"


def run(ctx: StageContext) -> None:
    """Pretrain every method on planner data, for each suite and seed."""
    try:
        run_phase(ctx, PHASE)
    except INPUT_ERRORS as exc:
        raise StageInputError(f"{PHASE}: {exc}") from exc


STAGE = Stage(
    name="pretrain",
    # no result depends on train.workers, train.checkpoint_every_epochs or parallel: left out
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
