"""Stage ``evaluate``: every method on the 6 held-out tasks of each suite (3 in the train world,
3 in the test world), ``evaluate.trials_per_task`` seeded trials each, for every training seed
-> ``stages/evaluate/<suite>/trials.parquet`` and ``datasets/<suite>/eval_rollouts`` (LeRobot,
one episode per trial). Jobs run on a process pool (``evaluate.workers``) or on Ray
(``parallel.executor: ray``, ``parallel.ray_address``). Each finished job is kept in the
stage's scratch folder (keyed by its fingerprint) until the stage succeeds, so a rerun after a
killed run computes only the jobs that had not finished.
"""

from __future__ import annotations

import numpy as np

from bcnav_pipeline.config import EvaluateParams, Params
from bcnav_pipeline.data import stage_provenance, write_dataset
from bcnav_pipeline.evaluation.episodes import ROLLOUT_FEATURES, rollout_episode
from bcnav_pipeline.evaluation.metrics import average_demonstration
from bcnav_pipeline.evaluation.plan import checkpoint_phase, evaluable_methods, job_costs, plan_jobs
from bcnav_pipeline.evaluation.trials import trials_frame
from bcnav_pipeline.evaluation.worker import run_job
from bcnav_pipeline.parallel import JobRunner, ResultStore, map_resumable
from bcnav_pipeline.pipeline import Stage, StageContext, StageInputError
from bcnav_pipeline.report.loaders import human_eval_path, load_human_demos, trials_path
from bcnav_pipeline.training.checkpoint import CheckpointError
from bcnav_pipeline.training.layout import phase_dir

NAME = "evaluate"


def _rollouts_path(suite: str) -> str:
    return f"datasets/{suite}/eval_rollouts"


def _inputs(params: Params) -> list[str]:
    paths = []
    for suite in params.suites:
        paths.append(human_eval_path(suite))
        for method in evaluable_methods(params):
            phase = checkpoint_phase(method)
            if phase is not None and phase_dir(phase, suite) not in paths:
                paths.append(phase_dir(phase, suite))
    return paths


def _outputs(params: Params) -> list[str]:
    return [p for suite in params.suites for p in (trials_path(suite), _rollouts_path(suite))]


def run(ctx: StageContext) -> None:
    """Roll out every method on the held-out tasks; write trials and rollout datasets."""
    p = ctx.params
    ev = p.evaluate
    references: dict[tuple[str, str], np.ndarray] = {}
    for suite in p.suites:
        try:
            demos = load_human_demos(ctx.input_path(human_eval_path(suite)))
        except ValueError as exc:
            raise StageInputError(str(exc)) from None
        for key, paths in demos.items():
            references[key] = average_demonstration(paths, ev.path_resample_points)
    jobs = plan_jobs(p, references, lambda rel: str(ctx.input_path(rel)))
    missing = sorted({(j.world, j.task_id) for j in jobs} - set(references))
    if missing:
        ctx.record("tasks_without_human_demos", [f"{w}/{t}" for w, t in missing])
    ctx.record_seed("evaluate", ev.seed)
    ctx.record_seed("training_seeds", list(p.train.seeds))
    store = ResultStore(ctx.scratch_dir())
    with (ctx.progress("evaluation jobs", total=len(jobs)) as bar,
          JobRunner.from_params(p.parallel, ev.workers) as runner):
        try:
            results, resumed = map_resumable(runner, run_job, jobs, store, key=lambda job: job.key,
                                             costs=job_costs(jobs),
                                             on_done=lambda _index, _result: bar.advance())
        except CheckpointError as exc:
            raise StageInputError(str(exc)) from None
    ctx.record("jobs", len(jobs))
    ctx.record("jobs_resumed", resumed)
    fps = round(p.sim.control_rate_hz)
    for suite in p.suites:
        rollouts = [r for job, rs in zip(jobs, results) if job.suite == suite for r in rs]
        table = trials_frame([r.record for r in rollouts])
        table.to_parquet(ctx.output_path(trials_path(suite)), index=False)
        write_dataset(ctx.output_path(_rollouts_path(suite)), f"bcnav/{suite}_eval_rollouts",
                      fps, ROLLOUT_FEATURES, [rollout_episode(r) for r in rollouts],
                      provenance=stage_provenance(ctx, suite=suite))
        ctx.record(f"{suite}.trials", len(table))
        ctx.record(f"{suite}.success_rate", {
            m: float(g["success"].mean()) for m, g in table.groupby("method", sort=True)})
        ctx.record(f"{suite}.decision_steps", int(table["decision_steps"].sum()))


STAGE = Stage(
    name=NAME,
    # no result depends on evaluate.workers or parallel: left out (a rerun that resumes a killed
    # one may use other workers or another executor)
    params=("suites", "sim", "nav", "features", "actions",
            *(f"evaluate.{key}" for key in EvaluateParams.model_fields if key != "workers"),
            "train.seeds", "train.methods"),
    inputs=_inputs,
    outputs=_outputs,
    run=run,
)
