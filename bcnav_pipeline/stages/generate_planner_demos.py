"""Stage generate_planner_demos: D_nav, planner demonstrations at the control rate (paper
§3.4.1, §4.2).

For each suite, ``generate.episodes_per_suite`` seeded random start/goal pairs in the suite's
train world (episode k uses seed ``generate.seed + k``), driven by the planner demonstrator
(:mod:`bcnav_pipeline.demos.planner`) over ``generate.workers`` processes or on Ray
(``parallel.executor``). Successful episodes are written, in episode order, to
``datasets/<suite>/planner_raw``; failed ones are dropped and counted in ``run.json``
(``<suite>.dropped``, by reason). Same seed, same bytes, whatever the executor and the number
of workers.
"""

from __future__ import annotations

import itertools
import time
from collections import Counter

from bcnav_pipeline.config import Params
from bcnav_pipeline.data.features import raw_features
from bcnav_pipeline.data.provenance import stage_provenance
from bcnav_pipeline.data.writer import write_dataset
from bcnav_pipeline.demos.planner import DemoJob, DemoOutcome, outcome_to_episode, run_demo_job
from bcnav_pipeline.parallel import JobRunner
from bcnav_pipeline.pipeline import Stage, StageContext, StageError

NAME = "generate_planner_demos"


def _outputs(params: Params) -> list[str]:
    return [f"datasets/{suite}/planner_raw" for suite in params.suites]


def run(ctx: StageContext) -> None:
    """Planner demonstrations per suite -> datasets/<suite>/planner_raw."""
    p = ctx.params
    gen = p.generate
    n = gen.episodes_per_suite
    workers = max(1, min(gen.workers, ctx.workers, n * len(p.suites)))
    ctx.record_seed("generate", gen.seed)
    ctx.record("workers", workers)
    # One pool for all suites, outcomes in job order: a suite is written (here, in the main
    # process) while the workers already run the next suite's episodes.
    jobs = [
        DemoJob(world=suite.train_world, episode_index=k, seed=gen.seed + k, params=p)
        for suite in p.suites.values()
        for k in range(n)
    ]
    t0 = time.perf_counter()
    with (JobRunner.from_params(p.parallel, workers) as runner,
          ctx.progress("planner demos", total=len(jobs)) as bar):
        outcomes = runner.imap(run_demo_job, jobs)
        for suite_name, suite in p.suites.items():
            done = []
            for outcome in itertools.islice(outcomes, n):
                done.append(outcome)
                bar.advance()
            _write_suite(ctx, suite_name, suite.train_world, done, time.perf_counter() - t0)
            t0 = time.perf_counter()


def _write_suite(ctx: StageContext, suite_name: str, world: str, outcomes: list[DemoOutcome],
                 seconds: float) -> None:
    p = ctx.params
    kept = [o for o in outcomes if o.success]
    dropped = Counter(o.failure for o in outcomes if not o.success)
    if not kept:
        raise StageError(
            f"{suite_name}: all {len(outcomes)} planner demonstrations in {world} failed "
            f"({dict(dropped)})"
        )
    summary = write_dataset(
        ctx.output_path(f"datasets/{suite_name}/planner_raw"),
        f"bcnav/{suite_name}_planner_raw",
        round(p.sim.control_rate_hz),
        raw_features(p.sim.lidar.num_beams),
        [outcome_to_episode(o) for o in kept],
        provenance=stage_provenance(ctx, suite=suite_name, world=world, seed=p.generate.seed,
                                    episodes_requested=len(outcomes)),
    )
    ctx.record(f"{suite_name}.world", world)
    ctx.record(f"{suite_name}.episodes_requested", len(outcomes))
    ctx.record(f"{suite_name}.episodes_kept", len(kept))
    ctx.record(f"{suite_name}.episodes_dropped", len(outcomes) - len(kept))
    ctx.record(f"{suite_name}.dropped", dict(sorted(dropped.items())))
    ctx.record(f"{suite_name}.dropped_seeds", [o.seed for o in outcomes if not o.success])
    ctx.record(f"{suite_name}.frames", summary.num_frames)
    ctx.record(f"{suite_name}.generate_s", round(seconds, 3))
    ctx.record(f"{suite_name}.write_s", round(summary.write_seconds, 3))


STAGE = Stage(
    name=NAME,
    # generate.workers and parallel are left out on purpose: the data do not depend on them.
    params=("suites", "sim", "actions", "nav", "generate.episodes_per_suite",
            "generate.min_start_goal_distance_m", "generate.seed"),
    inputs=lambda p: [],
    outputs=_outputs,
    run=run,
)
