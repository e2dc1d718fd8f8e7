"""Navigation benchmark: global plan time, local-planner ticks/s, planner-only navigation
success per world, and planner demonstrations per second per suite with 1 and 2 workers.

Usage::

    python -m bcnav_pipeline.benchmarks.nav                     # everything, default sizes
    python -m bcnav_pipeline.benchmarks.nav --only plan ticks
    python -m bcnav_pipeline.benchmarks.nav --only success --pairs 100
    python -m bcnav_pipeline.benchmarks.nav --only demos --episodes 40 --workers 1 2

* ``plan``: on the largest built-in world (by area), the time of a fresh global plan (the
  Dijkstra potential from a new goal plus the path extraction) and of a re-plan to the same
  goal from another start (path extraction only), median over ``--plans`` random pairs.
* ``ticks``: :meth:`DWAPlanner.command` calls per second at random collision-free poses with
  random waypoints 2 m away in the same world (one tick = one control decision).
* ``success``: ``--pairs`` seeded random start/goal pairs per world (the generation sampler)
  driven by the planner demonstrator in the simulator; success = goal within tolerance with no
  collision. Target: >= 98 % in every world.
* ``demos``: ``--episodes`` planner demonstrations per suite (train world) through the stage's
  fan-out (:func:`bcnav_pipeline.parallel.run_jobs`), without writing the dataset; demos/s and
  the projected time of ``generate.episodes_per_suite`` episodes per suite. Target: default
  generation (2 x 200) in under 2 minutes.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from collections import Counter

import numpy as np

SECTIONS = ("plan", "ticks", "success", "demos")


def _largest_world() -> str:
    from bcnav_pipeline.worlds.loader import list_worlds, load_world

    return max(list_worlds(), key=lambda n: math.prod(load_world(n).size_xy_m))


def bench_plan(plans: int, seed: int) -> None:
    from bcnav_pipeline.config import Params
    from bcnav_pipeline.nav.global_planner import GlobalPlanner
    from bcnav_pipeline.nav.sampling import sample_start_goal
    from bcnav_pipeline.nav.stack import NavStack
    from bcnav_pipeline.worlds.loader import load_world

    p = Params()
    name = _largest_world()
    world = load_world(name)
    t0 = time.perf_counter()
    stack = NavStack.build(world, p.nav, p.sim)
    build_s = time.perf_counter() - t0
    rng = np.random.default_rng(seed)
    pairs = [sample_start_goal(stack, rng, 10.0) for _ in range(plans)]
    fresh_ms, replan_ms, lengths = [], [], []
    for k, pair in enumerate(pairs):
        planner = GlobalPlanner(stack.planning_costmap, p.nav.global_planner.cost_weight,
                                stack.global_planner.min_clearance_m)
        t = time.perf_counter()
        path = planner.plan(np.array(pair.start[:2]), np.array(pair.goal))
        fresh_ms.append((time.perf_counter() - t) * 1e3)
        other = pairs[(k + 1) % len(pairs)].start
        t = time.perf_counter()
        planner.plan(np.array(other[:2]), np.array(pair.goal))
        replan_ms.append((time.perf_counter() - t) * 1e3)
        lengths.append(float(np.hypot(*np.diff(path, axis=0).T).sum()))
    ny, nx = stack.planning_costmap.shape
    print(f"[plan] world {name} {world.size_xy_m[0]:g}x{world.size_xy_m[1]:g} m, planning grid "
          f"{nx}x{ny} cells at {p.nav.global_planner.resolution_m} m; stack build {build_s:.2f} s")
    print(f"[plan] fresh plan (potential + path): median {statistics.median(fresh_ms):.1f} ms, "
          f"max {max(fresh_ms):.1f} ms over {plans} plans (target <= 25 ms); mean path "
          f"{statistics.mean(lengths):.1f} m")
    print(f"[plan] re-plan to the same goal: median {statistics.median(replan_ms):.2f} ms")


def bench_ticks(ticks: int, seed: int) -> None:
    from bcnav_pipeline.config import Params
    from bcnav_pipeline.nav.sampling import sample_start_goal
    from bcnav_pipeline.nav.stack import NavStack
    from bcnav_pipeline.worlds.loader import load_world

    p = Params()
    name = _largest_world()
    stack = NavStack.build(load_world(name), p.nav, p.sim)
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(64):
        start = sample_start_goal(stack, rng, 2.0).start
        ang = rng.uniform(-math.pi / 2, math.pi / 2) + start[2]
        wp = np.array([start[0] + 2 * math.cos(ang), start[1] + 2 * math.sin(ang)])
        vel = (float(rng.uniform(0, 1)), float(rng.uniform(-1, 1)))
        cases.append((np.array(start), vel, wp))
    dwa = stack.local_planner
    rates = []
    per_waypoint = 25  # ~ one 2 m decision at the control rate; the goal map is built once
    for _ in range(3):
        t = time.perf_counter()
        for k in range(ticks):
            pose, vel, wp = cases[(k // per_waypoint) % len(cases)]
            dwa.command(pose, vel, wp)
        rates.append(ticks / (time.perf_counter() - t))
    samples = p.nav.local.linear_samples * p.nav.local.angular_samples
    print(f"[ticks] DWA on {name}: {statistics.median(rates):,.0f} ticks/s "
          f"({samples} trajectories x {p.nav.local.sim_time_s:g} s each, a new waypoint every "
          f"{per_waypoint} ticks; target >= ~1000)")


def bench_success(worlds: list[str], pairs: int, seed: int) -> None:
    from bcnav_pipeline.config import Params
    from bcnav_pipeline.demos.planner import DemoJob, run_demo_job

    p = Params()
    for name in worlds:
        t = time.perf_counter()
        outcomes = [run_demo_job(DemoJob(name, k, seed + k, p)) for k in range(pairs)]
        elapsed = time.perf_counter() - t
        ok = sum(o.success for o in outcomes)
        failures = Counter(o.failure for o in outcomes if not o.success)
        collisions = failures.get("collision", 0)
        frames = sum(o.result.num_frames for o in outcomes if o.result is not None)
        print(f"[success] {name}: {ok}/{pairs} = {100 * ok / pairs:.1f} % "
              f"(target >= 98 %), collisions {collisions}, failures {dict(failures)}; "
              f"{frames / pairs:.0f} frames/episode, {frames / elapsed:,.0f} frames/s", flush=True)


def bench_demos(episodes: int, workers: list[int], seed: int) -> None:
    from bcnav_pipeline.config import Params
    from bcnav_pipeline.demos.planner import DemoJob, run_demo_job
    from bcnav_pipeline.parallel import run_jobs

    p = Params()
    total_s = {w: 0.0 for w in workers}
    for suite_name, suite in p.suites.items():
        jobs = [DemoJob(suite.train_world, k, seed + k, p) for k in range(episodes)]
        for w in workers:
            t = time.perf_counter()
            outcomes = run_jobs(run_demo_job, jobs, workers=w)
            elapsed = time.perf_counter() - t
            ok = sum(o.success for o in outcomes)
            projected = elapsed / episodes * p.generate.episodes_per_suite
            total_s[w] += projected
            print(f"[demos] {suite_name} ({suite.train_world}), {w} worker(s): "
                  f"{episodes / elapsed:.2f} demos/s ({ok}/{episodes} kept), "
                  f"projected {p.generate.episodes_per_suite} episodes: {projected:.0f} s",
                  flush=True)
    for w in workers:
        print(f"[demos] projected default generation ({len(p.suites)} x "
              f"{p.generate.episodes_per_suite}) with {w} worker(s): {total_s[w]:.0f} s "
              f"(target < 120 s, dataset writing not included)")


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+", choices=SECTIONS, default=list(SECTIONS))
    parser.add_argument("--plans", type=int, default=20)
    parser.add_argument("--ticks", type=int, default=2000)
    parser.add_argument("--pairs", type=int, default=50)
    parser.add_argument("--worlds", nargs="+",
                        default=["simple_train", "simple_test", "urban_train", "urban_test"])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--workers", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--seed", type=int, default=1000)
    args = parser.parse_args(argv)
    if "plan" in args.only:
        bench_plan(args.plans, args.seed)
    if "ticks" in args.only:
        bench_ticks(args.ticks, args.seed)
    if "success" in args.only:
        bench_success(args.worlds, args.pairs, args.seed)
    if "demos" in args.only:
        bench_demos(args.episodes, args.workers, args.seed)


if __name__ == "__main__":
    main()
