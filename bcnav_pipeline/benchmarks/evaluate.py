"""Evaluation benchmark: rollout throughput per process, 1 vs 2 processes, and the projected
wall time of the paper-scale ``evaluate`` stage.

Usage::

    python -m bcnav_pipeline.benchmarks.evaluate                      # everything
    python -m bcnav_pipeline.benchmarks.evaluate --only rate --trials 6
    python -m bcnav_pipeline.benchmarks.evaluate --checkpoints stages/finetune/simple

* ``rate``: ``bc`` with the full stack (scan, feature stack, model, waypoint, DWA local
  planner, simulator) on the first eval task of every built-in world: decision steps per
  second and control ticks per second in one process, the median of ``--repeats`` passes.
  Target: >= 1,000 decision steps/s.
* ``breakdown``: where a bc decision's time goes (scan, policy, goal map, the compiled drive
  loop, the rest), and the rate with the drive loop through ``sim.step`` (the loop the dynamic
  motion model runs) instead of the compiled one.
* ``scale``: the same jobs on a :class:`~bcnav_pipeline.parallel.JobRunner` with 1 and 2
  warm processes; speed-up (target >= 1.8x).
* ``paper``: mean wall time per trial of every method on a sample of trials, projected to the
  default params (2 suites x 6 tasks x 50 trials x every evaluated row, one seed) over 2 workers
  (target < 5 min).

Checkpoints: ``--checkpoints DIR`` holding ``<method>/seed-0`` folders (e.g. a finetune
stage's suite folder); by default untrained checkpoints are made in a temporary folder, so
the figures measure cost, not skill (a trained policy that reaches the goal sooner is
cheaper per trial).
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

SECTIONS = ("rate", "breakdown", "scale", "paper")
RATE_REPEATS = 3


def _untrained_checkpoints(folder: Path) -> Path:
    """``folder/<method>/seed-0``, untrained, for every trained method an evaluated row runs."""
    import numpy as np
    import torch

    from bcnav_pipeline.policies import compute_stats, default_config, get_method, make_policy
    from bcnav_pipeline.training.checkpoint import save_checkpoint
    from bcnav_pipeline.benchmarks.synthetic_data import control_episodes, decision_episodes
    from bcnav_pipeline.evaluation.plan import CHECKPOINT_OF
    from bcnav_pipeline.training.data import table_from_frames
    from bcnav_pipeline.training.run_one import prepare_table

    for method in sorted({source[1] for source in CHECKPOINT_OF.values() if source is not None}):
        config = default_config(method)
        frames = decision_episodes(2, 8) if get_method(method).data_rate == "decision" \
            else control_episodes(2, 16)
        table = prepare_table(method, config, table_from_frames(frames))
        torch.manual_seed(0)
        np.random.seed(0)
        save_checkpoint(folder / method / "seed-0",
                        make_policy(method, config, compute_stats(method, config, table.columns)))
    return folder


def _jobs(params, checkpoints: Path, methods: list[str], trials: int, worlds: list[str]):
    from bcnav_pipeline.evaluation import methods as method_names
    from bcnav_pipeline.evaluation.plan import CHECKPOINT_OF, EVALUATE_PARAMS, EvalJob
    from bcnav_pipeline.worlds import load_world

    data = params.nested_slice(EVALUATE_PARAMS)
    jobs = []
    for name in worlds:
        task_id = min(load_world(name).tasks_of_kind("eval"))
        for method in methods:
            source = CHECKPOINT_OF[method]
            ckpt = None if source is None else str(checkpoints / source[1] / "seed-0")
            route = None
            if method == method_names.HUMAN_ROUTE:
                route = _stand_in_route(params, name, task_id)
            jobs.append(EvalJob(suite="bench", world_role="train", world=name, task_id=task_id,
                                method=method, seed=0, trials=tuple(range(trials)),
                                checkpoint=ckpt, reference_xy=route, params=data))
    return jobs


def _stand_in_route(params, world: str, task_id: int) -> tuple[tuple[float, float], ...]:
    """The global plan from the task's start to its goal: the route ``human_route`` drives
    here in place of the average held-out demonstration (which a benchmark does not record;
    the cost is the same drive along a path)."""
    from bcnav_pipeline.parallel.world_cache import world_runtime

    sim, stack = world_runtime(world, params.sim, params.nav)
    task = sim.world.tasks[task_id]
    path = stack.global_planner.plan(task.start_xy_m, task.goal_xy_m)
    return tuple((float(x), float(y)) for x, y in path)


def _warm(jobs) -> None:
    """Run one trial of every job first: every world's simulation and nav stack built, every
    policy loaded, as in a long-running worker."""
    from bcnav_pipeline.evaluation.worker import run_job

    for job in jobs:
        run_job(dataclasses.replace(job, trials=(0,)))


def _totals(results) -> tuple[int, int, int]:
    rollouts = [r for rs in results for r in rs]
    return (len(rollouts), sum(r.record.decision_steps for r in rollouts),
            sum(len(r.commands) for r in rollouts))


def bench_rate(params, checkpoints: Path, trials: int, worlds: list[str],
               repeats: int = RATE_REPEATS) -> None:
    """The same jobs ``repeats`` times after the warm-up (identical work each pass: trials
    are seeded); the figure is the median pass, the passes are printed too (a shared host's
    noise moves single passes by 10-20 %)."""
    import statistics

    from bcnav_pipeline.evaluation.worker import run_job

    jobs = _jobs(params, checkpoints, ["bc"], trials, worlds)
    _warm(jobs)
    walls = []
    for _ in range(repeats):
        t = time.perf_counter()
        results = [run_job(j) for j in jobs]
        walls.append(time.perf_counter() - t)
    wall = statistics.median(walls)
    n, decisions, ticks = _totals(results)
    passes = ", ".join(f"{decisions / w:,.0f}" for w in walls)
    print(f"[rate] bc, full stack, one process: {n} trials, {decisions} decisions, {ticks} "
          f"control ticks in {wall:.2f} s (median of {repeats} passes) -> "
          f"{decisions / wall:,.1f} decision steps/s, {ticks / wall:,.0f} ticks/s "
          f"({ticks / max(decisions, 1):.1f} ticks per decision; passes: {passes} /s; "
          "target >= 1,000 decision steps/s)")


class _Timer:
    """Wraps a callable and adds up its wall time."""

    def __init__(self, fn) -> None:
        self.fn, self.seconds = fn, 0.0

    def __call__(self, *args, **kwargs):
        started = time.perf_counter()
        try:
            return self.fn(*args, **kwargs)
        finally:
            self.seconds += time.perf_counter() - started


def bench_breakdown(params, checkpoints: Path, trials: int, worlds: list[str]) -> None:
    from unittest import mock

    from bcnav_pipeline.evaluation import controllers, rollout
    from bcnav_pipeline.evaluation.worker import run_job
    from bcnav_pipeline.nav import drive
    from bcnav_pipeline.nav.local_planner import DWAPlanner
    from bcnav_pipeline.sim import Simulation

    jobs = _jobs(params, checkpoints, ["bc"], trials, worlds)
    _warm(jobs)
    timers = {
        "scan": _Timer(Simulation.scan),
        "policy": _Timer(controllers.PolicyChooser.push_and_choose),
        "goal map": _Timer(DWAPlanner.goal_potential),
        "drive loop": _Timer(drive.kinematic_drive_loop),
    }
    with (mock.patch.object(Simulation, "scan", lambda self, *a, **k: timers["scan"](self, *a, **k)),
          mock.patch.object(controllers.PolicyChooser, "push_and_choose",
                            lambda self, *a: timers["policy"](self, *a)),
          mock.patch.object(DWAPlanner, "goal_potential",
                            lambda self, *a: timers["goal map"](self, *a)),
          mock.patch.object(drive, "kinematic_drive_loop", timers["drive loop"])):
        t = time.perf_counter()
        results = [run_job(j) for j in jobs]
        wall = time.perf_counter() - t
    _, decisions, ticks = _totals(results)
    rest = wall - sum(tm.seconds for tm in timers.values())
    parts = ", ".join(f"{name} {tm.seconds / decisions * 1e3:.3f}" for name, tm in timers.items())
    print(f"[breakdown] per bc decision [ms] ({decisions} decisions, {ticks / decisions:.1f} ticks "
          f"each): {parts}, rest {rest / decisions * 1e3:.3f}; total {wall / decisions * 1e3:.3f}")
    original = rollout.run_waypoint_trial
    with mock.patch.object(rollout, "run_waypoint_trial",
                           lambda *a, **k: original(*a, **{**k, "compiled": False})):
        t = time.perf_counter()
        results = [run_job(j) for j in jobs]
        python_wall = time.perf_counter() - t
    print(f"[breakdown] drive loop through sim.step instead (the dynamic model's): "
          f"{decisions / python_wall:,.1f} decision steps/s (compiled, timers off: see [rate]; "
          f"with timers {decisions / wall:,.1f})")


def bench_scale(params, checkpoints: Path, trials: int, worlds: list[str]) -> None:
    """1 vs 2 warm processes (this one, or 2 spawned workers; caches filled by a warm-up pass
    first), the way the stage's :class:`~bcnav_pipeline.parallel.JobRunner` uses them; start-up
    is reported apart."""
    from bcnav_pipeline.evaluation.worker import run_job
    from bcnav_pipeline.parallel.job_runner import JobRunner

    per_world = _jobs(params, checkpoints, ["bc", "planner"], trials, worlds)
    warmup = [dataclasses.replace(j, trials=(0,)) for j in per_world]
    # one job per trial, so the comparison measures the processes, not how evenly a few
    # unequal jobs split over them
    jobs = [dataclasses.replace(j, trials=(k,)) for j in per_world for k in j.trials]
    walls = {}
    for workers in (1, 2):
        t = time.perf_counter()
        with JobRunner("process", workers) as runner:
            runner.map(run_job, warmup * workers)
            startup = time.perf_counter() - t
            t = time.perf_counter()
            results = runner.map(run_job, jobs)
            walls[workers] = time.perf_counter() - t
        n, decisions, _ = _totals(results)
        print(f"[scale] {workers} warm process(es): {len(jobs)} jobs, {n} trials, {decisions} "
              f"decisions in {walls[workers]:.2f} s ({decisions / walls[workers]:,.1f} "
              f"decisions/s; start-up + warm-up {startup:.1f} s)")
    print(f"[scale] speed-up 2 vs 1: {walls[1] / walls[2]:.2f}x (target >= 1.8x; needs 2 idle "
          "cores)")


def bench_paper(params, checkpoints: Path, trials: int, worlds: list[str]) -> None:
    from bcnav_pipeline.config import Params
    from bcnav_pipeline.evaluation.worker import run_job

    methods = list(params.evaluate.methods)
    per_trial = {}
    for method in methods:
        jobs = _jobs(params, checkpoints, [method], trials, worlds)
        _warm(jobs)
        t = time.perf_counter()
        results = [run_job(j) for j in jobs]
        per_trial[method] = (time.perf_counter() - t) / max(_totals(results)[0], 1)
        print(f"[paper] {method}: {per_trial[method]:.3f} s per trial")
    d = Params()
    n_tasks = 6
    total_s = sum(per_trial.values()) * len(d.suites) * n_tasks * d.evaluate.trials_per_task
    workers = d.evaluate.workers
    print(f"[paper] projected paper-scale evaluate ({len(d.suites)} suites x {n_tasks} tasks x "
          f"{d.evaluate.trials_per_task} trials x {len(methods)} methods, 1 seed): "
          f"{total_s / 60:.1f} CPU-min, {total_s / workers / 60:.1f} min on {workers} workers "
          "(target < 5 min)")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bcnav bench evaluate", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", nargs="+", choices=SECTIONS, default=list(SECTIONS))
    parser.add_argument("--trials", type=int, default=4, help="Trials per job.")
    parser.add_argument("--worlds", nargs="+", default=None, help="Default: all built-in.")
    parser.add_argument("--repeats", type=int, default=RATE_REPEATS,
                        help="Timed passes of the rate section (the median is reported).")
    parser.add_argument("--checkpoints", type=Path, default=None,
                        help="Folder of <method>/seed-0 checkpoints (default: untrained).")
    args = parser.parse_args(argv)
    from bcnav_pipeline.config import Params
    from bcnav_pipeline.worlds import list_worlds

    params = Params()
    worlds = args.worlds or list_worlds()
    with tempfile.TemporaryDirectory(prefix="bcnav-bench-eval-") as tmp:
        checkpoints = args.checkpoints or _untrained_checkpoints(Path(tmp))
        for section in args.only:
            if section == "rate":
                bench_rate(params, checkpoints, args.trials, worlds, max(1, args.repeats))
                continue
            {"breakdown": bench_breakdown, "scale": bench_scale, "paper": bench_paper}[section](
                params, checkpoints, args.trials, worlds)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
