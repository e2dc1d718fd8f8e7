"""Simulation benchmark: full scans (lidar + semantic) per second and kinematic steps with
collision checks per second, per world, in one process and in a pool of processes.

Usage::

    python -m bcnav_pipeline.benchmarks.sim                   # all four worlds, 1 and 2 procs
    python -m bcnav_pipeline.benchmarks.sim --worlds simple_train --repeats 3
    bcnav bench sim --scans 1000 --steps 10000

Scans are taken at random poses in the world's spawn regions (a new pose before every scan, so
the ray endpoints change as they do while driving). Steps drive a unicycle with random
(v, omega) changes every 10 steps through the world; a step that collides counts like any
other and the robot is put back on a random spawn point. Each figure is the median over
``--repeats`` timed runs. In the pool rows every process runs the same measurement at the same
time; "scans/s" and "steps/s" are the median wall-clock rate of one process, "total" that
times the number of processes, and "per CPU-s" the rate per second of CPU time the process
actually got (on a machine shared with other work, that is what one idle core would give).
Targets on the 2-core development machines: >= 2,000 scans/s and >= 30,000 steps/s per process.
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import statistics
import time

import numpy as np

WORLDS = ("simple_train", "simple_test", "urban_train", "urban_test")


def _measure(world_name: str, scans: int, steps: int, repeats: int, seed: int) -> dict[str, list[float]]:
    """Rates (per second) of ``repeats`` timed runs of each kind, in this process."""
    from bcnav_pipeline.config import SimParams
    from bcnav_pipeline.sim import Simulation
    from bcnav_pipeline.worlds import load_world
    from bcnav_pipeline.worlds.geometry import sample_spawn_points

    world = load_world(world_name)
    rng = np.random.default_rng(seed)
    rates: dict[str, list[float]] = {"scans": [], "scans_cpu": [], "steps": [], "steps_cpu": []}
    with Simulation(world, SimParams(), seed=seed) as sim:
        poses = sample_spawn_points(world, rng, scans)
        yaws = rng.uniform(-math.pi, math.pi, scans)
        for _ in range(repeats):
            start, start_cpu = time.perf_counter(), time.process_time()
            for (x, y), yaw in zip(poses, yaws):
                sim.set_pose(x, y, yaw)
                sim.scan()
            rates["scans"].append(scans / (time.perf_counter() - start))
            rates["scans_cpu"].append(scans / max(time.process_time() - start_cpu, 1e-9))
        commands = np.column_stack(
            [rng.uniform(0.2, 1.0, steps // 10 + 1), rng.uniform(-1.0, 1.0, steps // 10 + 1)]
        )
        resets = sample_spawn_points(world, rng, 256)
        for _ in range(repeats):
            x, y = resets[0]
            sim.set_pose(x, y, 0.0)
            collisions = 0
            start, start_cpu = time.perf_counter(), time.process_time()
            for k in range(steps):
                v, w = commands[k // 10]
                if sim.step(v, w).collided:
                    collisions += 1
                    x, y = resets[collisions % len(resets)]
                    sim.set_pose(x, y, w)
            rates["steps"].append(steps / (time.perf_counter() - start))
            rates["steps_cpu"].append(steps / max(time.process_time() - start_cpu, 1e-9))
    return rates


def _pool_worker(args: tuple) -> dict[str, list[float]]:
    return _measure(*args)


def _fmt(rate: float, width: int = 10) -> str:
    return f"{rate:>{width},.0f}"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="bcnav bench sim", description=__doc__.split("\n\n")[0])
    parser.add_argument("--worlds", nargs="+", default=list(WORLDS))
    parser.add_argument("--scans", type=int, default=2000, help="Scans per timed run.")
    parser.add_argument("--steps", type=int, default=30000, help="Steps per timed run.")
    parser.add_argument("--repeats", type=int, default=5, help="Timed runs; medians are printed.")
    parser.add_argument("--workers", type=int, default=2, help="Pool size (0: skip the pool).")
    args = parser.parse_args(argv)

    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    print(
        f"sim benchmark: {args.scans} scans and {args.steps} steps per run, median of "
        f"{args.repeats} runs; {os.cpu_count()} CPUs, load average {load}"
    )
    print(
        f"{'world':<14}{'procs':>6}{'scans/s':>10}{'total':>10}{'per CPU-s':>11}"
        f"{'steps/s':>10}{'total':>10}{'per CPU-s':>11}"
    )
    for world in args.worlds:
        rows = [(1, [_measure(world, args.scans, args.steps, args.repeats, 0)])]
        if args.workers > 1:
            jobs = [(world, args.scans, args.steps, args.repeats, seed) for seed in range(args.workers)]
            with mp.get_context("spawn").Pool(args.workers) as pool:
                rows.append((args.workers, pool.map(_pool_worker, jobs)))
        for procs, results in rows:
            med = {k: statistics.median(r for res in results for r in res[k]) for k in results[0]}
            print(
                f"{world:<14}{procs:>6}{_fmt(med['scans'])}{_fmt(med['scans'] * procs)}"
                f"{_fmt(med['scans_cpu'], 11)}{_fmt(med['steps'])}{_fmt(med['steps'] * procs)}"
                f"{_fmt(med['steps_cpu'], 11)}",
                flush=True,
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
