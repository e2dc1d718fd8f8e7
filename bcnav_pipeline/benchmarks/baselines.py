"""End-to-end baselines benchmark: cost of one control tick of ``bojarski`` / ``pfeiffer``
rollouts, and of one scan.

Usage::

    python -m bcnav_pipeline.benchmarks.baselines                     # everything
    python -m bcnav_pipeline.benchmarks.baselines --only scan --scans 2000
    bcnav bench baselines --checkpoints stages/finetune/simple

* ``rollout``: the baselines' trials on the first eval task of every world, through
  :func:`bcnav_pipeline.evaluation.worker.run_job` (per 0.1 s tick: one scan and one
  simulator step per trial, one policy forward for the job's trials in lockstep; by default
  as many trials per job as the evaluate stage's) in one warm process: wall time per control
  tick, ticks/s,
  and CPU time per tick (what one idle core would give, on a machine shared with other work).
* ``scan``: :meth:`Simulation.scan` with the evaluation's lidar noise at random spawn poses:
  scans/s, and one scan's cost split into ``rayTestBatch`` and the Python around it
  (moving the sensor frame and :class:`~bcnav_pipeline.sim.sensors.RayCaster`'s readout).

Each figure is the median of ``--repeats`` timed runs. Checkpoints: ``--checkpoints DIR``
holding ``<method>/seed-0`` folders; by default untrained ones (cost, not skill: a trained
policy that collides sooner runs fewer ticks per trial, not cheaper ones).
"""

from __future__ import annotations

import argparse
import math
import statistics
import tempfile
import time
from pathlib import Path

SECTIONS = ("rollout", "scan")
METHODS = ("bojarski", "pfeiffer")


def bench_rollout(params, checkpoints: Path, trials: int, worlds: list[str], repeats: int) -> None:
    from bcnav_pipeline.benchmarks.evaluate import _jobs, _totals, _warm
    from bcnav_pipeline.evaluation.worker import run_job

    for method in METHODS:
        jobs = _jobs(params, checkpoints, [method], trials, worlds)
        _warm(jobs)
        wall_s, cpu_s, ticks = [], [], 0
        for _ in range(repeats):
            start, start_cpu = time.perf_counter(), time.process_time()
            results = [run_job(j) for j in jobs]
            n, _, ticks = _totals(results)
            wall_s.append((time.perf_counter() - start) / max(ticks, 1))
            cpu_s.append((time.process_time() - start_cpu) / max(ticks, 1))
        tick_s = statistics.median(wall_s)
        print(f"[rollout] {method}: {n} trials, {ticks} control ticks per run -> "
              f"{tick_s * 1e3:.3f} ms per tick ({1 / tick_s:,.0f} ticks/s; "
              f"{statistics.median(cpu_s) * 1e3:.3f} CPU-ms per tick)", flush=True)


def bench_scan(params, worlds: list[str], scans: int, repeats: int) -> None:
    for world_name in worlds:
        full_s, split = _measure_scans(params, world_name, scans, repeats)
        frame_s, ray_test_s, readout_s = split
        print(f"[scan] {world_name}: {1 / full_s:,.0f} scans/s ({full_s * 1e6:.0f} us); "
              f"rayTestBatch {ray_test_s * 1e6:.0f} us, Python {(frame_s + readout_s) * 1e6:.0f} "
              f"us (sensor frame {frame_s * 1e6:.0f} + readout {readout_s * 1e6:.0f})", flush=True)


def _measure_scans(params, world_name: str, scans: int, repeats: int
                   ) -> tuple[float, tuple[float, float, float]]:
    """Median seconds per full scan, and per (sensor-frame move, rayTestBatch, readout) part."""
    import numpy as np
    import pybullet as p

    from bcnav_pipeline.sim import Simulation
    from bcnav_pipeline.sim.scene import WORLD_GROUP, yaw_quaternion
    from bcnav_pipeline.worlds import load_world
    from bcnav_pipeline.worlds.geometry import sample_spawn_points

    world = load_world(world_name)
    sim_params = params.sim
    noise_m = params.evaluate.lidar_noise_std_m
    rng = np.random.default_rng(0)
    poses = [(float(x), float(y), float(yaw)) for (x, y), yaw in zip(
        sample_spawn_points(world, rng, scans), rng.uniform(-math.pi, math.pi, scans))]
    full, parts = [], []
    with Simulation(world, sim_params, seed=0) as sim:
        lut = sim.scene.is_target_lut
        caster, frame = sim._caster, sim._sensor_frame
        starts, ends = caster.robot_frame_rays()
        for _ in range(repeats):
            start = time.perf_counter()
            for pose in poses:
                sim.set_pose(*pose)
                sim.scan(lidar_noise_std_m=noise_m, rng=rng)
            full.append((time.perf_counter() - start) / scans)
            totals = [0.0, 0.0, 0.0]
            for x, y, yaw in poses:
                t0 = time.perf_counter()
                p.resetBasePositionAndOrientation(frame, [x, y, 0.0], yaw_quaternion(yaw),
                                                  physicsClientId=sim.client_id)
                t1 = time.perf_counter()
                hits = p.rayTestBatch(starts, ends, parentObjectUniqueId=frame,
                                      parentLinkIndex=-1, collisionFilterMask=WORLD_GROUP,
                                      physicsClientId=sim.client_id)
                t2 = time.perf_counter()
                caster.readout(hits, lut, noise_m, rng)
                t3 = time.perf_counter()
                totals[0] += t1 - t0
                totals[1] += t2 - t1
                totals[2] += t3 - t2
            parts.append([t / scans for t in totals])
    split = tuple(statistics.median(run[k] for run in parts) for k in range(3))
    return statistics.median(full), split


def main(argv: list[str] | None = None) -> int:
    from bcnav_pipeline.evaluation.plan import TRIALS_PER_JOB

    parser = argparse.ArgumentParser(prog="bcnav bench baselines", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--only", nargs="+", choices=SECTIONS, default=list(SECTIONS))
    parser.add_argument("--trials", type=int, default=TRIALS_PER_JOB,
                        help="Trials per world and method (one job, run in lockstep).")
    parser.add_argument("--scans", type=int, default=1000, help="Scans per world and timed run.")
    parser.add_argument("--repeats", type=int, default=3, help="Timed runs; medians are printed.")
    parser.add_argument("--worlds", nargs="+", default=None, help="Default: all built-in.")
    parser.add_argument("--checkpoints", type=Path, default=None,
                        help="Folder of <method>/seed-0 checkpoints (default: untrained).")
    args = parser.parse_args(argv)
    import torch

    from bcnav_pipeline.benchmarks.evaluate import _untrained_checkpoints
    from bcnav_pipeline.config import Params
    from bcnav_pipeline.worlds import list_worlds

    torch.set_num_threads(1)  # as in an evaluation worker (run_job sets its kernels too)
    params = Params()
    worlds = args.worlds or list_worlds()
    with tempfile.TemporaryDirectory(prefix="bcnav-bench-baselines-") as tmp:
        if "rollout" in args.only:
            checkpoints = args.checkpoints or _untrained_checkpoints(Path(tmp))
            bench_rollout(params, checkpoints, args.trials, worlds, args.repeats)
        if "scan" in args.only:
            bench_scan(params, worlds, args.scans, args.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
