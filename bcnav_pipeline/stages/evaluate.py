"""Stage ``evaluate``: every method on the 6 held-out tasks of each suite (3 in the train world,
3 in the test world), ``evaluate.trials_per_task`` seeded trials each, for every training seed
-> ``stages/evaluate/<suite>/trials.parquet`` and ``datasets/<suite>/eval_rollouts`` (LeRobot,
one episode per trial). Jobs run on a process pool (``evaluate.workers``) or on Ray
(``parallel.executor: ray``, ``parallel.ray_address``). Each finished job is kept in the
stage's scratch folder (keyed by its fingerprint) until the stage succeeds, so a rerun after a
killed run computes only the jobs that had not finished.

Units of reuse (``ctx.reuse``): one per suite, method and training seed, and one per suite for
a method without training (the planner), whatever ``train.seeds`` is. A unit's result is its
part file (:mod:`bcnav_pipeline.evaluation.parts`) in ``stages/evaluate/<suite>/units/``; it
depends on the params slice less the keys that only enumerate units, its suite's entry, the
held-out human demos (the references) and its own checkpoint folder. A unit whose fingerprint is
unchanged since the last successful run is carried over instead of evaluated again (adding a
training seed evaluates the new seed only); the trials table and the rollout dataset are then
built from every unit's part, in plan order, the same bytes as a run that computed them all.
"""

from __future__ import annotations

import numpy as np

from bcnav_pipeline.config import Params
from bcnav_pipeline.data import stage_provenance, write_dataset
from bcnav_pipeline.evaluation.episodes import ROLLOUT_FEATURES, rollout_episode
from bcnav_pipeline.evaluation.files import human_eval_path, load_human_demos, trials_path
from bcnav_pipeline.evaluation.metrics import average_demonstration
from bcnav_pipeline.evaluation.parts import part_path, read_part, units_dir, write_part
from bcnav_pipeline.evaluation.plan import (
    EVALUATE_PARAMS,
    UNIT_ENUMERATING_KEYS,
    EvalUnit,
    checkpoint_phase,
    eval_units,
    evaluable_methods,
    job_costs,
    plan_jobs,
)
from bcnav_pipeline.evaluation.trials import trials_frame
from bcnav_pipeline.evaluation.worker import TrialRollout, run_job
from bcnav_pipeline.parallel import JobRunner, ResultStore, map_resumable
from bcnav_pipeline.pipeline import Stage, StageContext, StageInputError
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
    return [p for suite in params.suites
            for p in (trials_path(suite), _rollouts_path(suite), units_dir(suite))]


def _unit_fingerprint(ctx: StageContext, unit: EvalUnit, shared: dict, suites: dict) -> dict:
    """What one unit's trials are a function of, besides the code and its key (suite, method,
    seed): the shared params, its suite's entry, the held-out demos its references come from
    and its checkpoint."""
    inputs = [human_eval_path(unit.suite), *([unit.checkpoint] if unit.checkpoint else [])]
    return {"params": {**shared, "suite": suites[unit.suite]},
            "inputs": {rel: ctx.input_hash(rel) for rel in inputs}}


def run(ctx: StageContext) -> None:
    """Roll out every method on the held-out tasks (the units not carried over from the last
    run); write the units' parts, the trials and the rollout datasets."""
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
    plan = plan_jobs(p, references, lambda rel: str(ctx.input_path(rel)))
    missing = sorted({(j.world, j.task_id) for j in plan} - set(references))
    if missing:
        ctx.record("tasks_without_human_demos", [f"{w}/{t}" for w, t in missing])
    ctx.record_seed("evaluate", ev.seed)
    ctx.record_seed("training_seeds", list(p.train.seeds))

    for suite in p.suites:
        ctx.output_path(units_dir(suite)).mkdir(exist_ok=True)
    shared = ctx.params_slice(exclude=UNIT_ENUMERATING_KEYS)
    suites = ctx.params.slice(["suites"])["suites"]
    units = eval_units(p)
    computed = {unit.key for unit in units
                if not ctx.reuse(unit.key, _unit_fingerprint(ctx, unit, shared, suites),
                                 [part_path(unit)])}
    jobs = [job for job in plan if job.unit in computed]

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
    ctx.record("jobs_reused", len(plan) - len(jobs))

    # every unit's rollouts by (world, task, trial): computed ones from the jobs (and written
    # to their parts), reused ones from their parts
    by_unit: dict[str, list[TrialRollout]] = {key: [] for key in computed}
    for job, rollouts in zip(jobs, results):
        by_unit[job.unit].extend(rollouts)
    for unit in units:
        if unit.key in computed:
            write_part(ctx.output_path(part_path(unit)), by_unit[unit.key])
        else:
            by_unit[unit.key] = read_part(ctx.output_path(part_path(unit)))
    trial_of = {key: {(r.record.world, r.record.task_id, r.record.trial): r for r in rollouts}
                for key, rollouts in by_unit.items()}

    fps = round(p.sim.control_rate_hz)
    for suite in p.suites:
        rollouts = [trial_of[job.unit][(job.world, job.task_id, k)]
                    for job in plan if job.suite == suite for k in job.trials]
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
    params=EVALUATE_PARAMS,
    inputs=_inputs,
    outputs=_outputs,
    run=run,
)
