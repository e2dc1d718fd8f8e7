"""Work units of the ingest stage (scripting a demo, re-simulating a recording) and a process
pool to run them. Each process builds its simulator and navigation stack once per world.

Which scripted demonstrations a suite gets (:func:`script_jobs`): ``ingest.demos_per_task`` for
each ``human`` task of the train world and ``ingest.eval_demos_per_task`` for each ``eval`` task
of the train and the test world. Demo k of task T in world W uses the seed
``(ingest.seed * 1_000_003 + crc32("W/T/k")) % 2**31`` (attempt a adds a), so adding a task or
a demo leaves the others unchanged.
"""

from __future__ import annotations

import atexit
import json
import logging
import multiprocessing
import zlib
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any

from bcnav_pipeline.config import Params, SuiteParams
from bcnav_pipeline.data.episode import Episode
from bcnav_pipeline.demos.ingest import recording_to_episode
from bcnav_pipeline.demos.recording import Recording
from bcnav_pipeline.demos.scripted import scripted_demo
from bcnav_pipeline.worlds.loader import load_world

logger = logging.getLogger(__name__)

_CACHE: dict[tuple[str, str, str], Any] = {}


@dataclass(frozen=True)
class ScriptJob:
    """Scripted demonstration ``index`` of ``world``/``task_id`` with base seed ``seed``."""

    world: str
    task_id: str
    index: int
    seed: int


def demo_seed(base_seed: int, world: str, task_id: str, index: int) -> int:
    """The seed of scripted demo ``index`` of a task (module docstring)."""
    return (base_seed * 1_000_003 + zlib.crc32(f"{world}/{task_id}/{index}".encode())) % 2**31


def script_jobs(suite: SuiteParams, params: Params) -> list[ScriptJob]:
    """The scripted demonstrations of one suite, human tasks first (module docstring)."""
    ingest = params.ingest
    jobs: list[ScriptJob] = []
    wanted = [(suite.train_world, "human", ingest.demos_per_task)]
    wanted += [(suite.train_world, "eval", ingest.eval_demos_per_task)]
    if suite.test_world != suite.train_world:
        wanted += [(suite.test_world, "eval", ingest.eval_demos_per_task)]
    for world_name, kind, count in wanted:
        world = load_world(world_name)
        for task_id in sorted(world.tasks_of_kind(kind)):
            for k in range(count):
                jobs.append(ScriptJob(world_name, task_id, k,
                                      demo_seed(ingest.seed, world_name, task_id, k)))
    return jobs


def release_cached() -> None:
    """Close and forget this process's simulators and planners (also run at exit)."""
    for value in _CACHE.values():
        close = getattr(value, "close", None)
        if close is not None:
            close()
    _CACHE.clear()


atexit.register(release_cached)


def _cached(kind: str, world_name: str, params: Params, build: Callable[[], Any]) -> Any:
    key = (kind, world_name, json.dumps(params.slice(["sim", "nav", "ingest"]), sort_keys=True))
    if key not in _CACHE:
        _CACHE[key] = build()
    return _CACHE[key]


def _simulation(world_name: str, params: Params) -> Any:
    from bcnav_pipeline.sim import Simulation

    return _cached("sim", world_name, params,
                   lambda: Simulation(load_world(world_name), params.sim, 0))


def _router(world_name: str, params: Params) -> Any:
    from bcnav_pipeline.nav.stack import NavStack

    def build() -> Any:
        return NavStack.build(load_world(world_name), params.nav, params.sim).global_planner

    return _cached("router", world_name, params, build)


def run_script_job(job: ScriptJob, params: Params) -> Recording:
    """Drive one scripted demonstration in the simulator."""
    rec = scripted_demo(
        _simulation(job.world, params), _router(job.world, params), load_world(job.world),
        job.task_id, params.ingest.scripted, params.sim.robot, params.sim.control_rate_hz,
        params.sim.semantic.max_range_m, job.seed,
    )
    return rec.with_(origin=f"{job.world}/{job.task_id}/demo_{job.index:02d}.csv")


def run_episode_job(rec: Recording, params: Params) -> Episode:
    """Re-simulate one validated recording into a raw episode."""
    return recording_to_episode(rec, load_world(rec.world), _simulation(rec.world, params),
                                params.sim.control_rate_hz)


def _call[T, R](args: tuple[Callable[[T, Params], R], T, Params]) -> R:
    fn, item, params = args
    return fn(item, params)


def map_jobs[T, R](
    fn: Callable[[T, Params], R], items: Sequence[T], params: Params, workers: int
) -> Iterator[R]:
    """``fn(item, params)`` for every item, in order; a spawn process pool when workers > 1."""
    if workers <= 1 or len(items) <= 1:
        for item in items:
            yield fn(item, params)
        return
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(workers, len(items)), mp_context=context) as pool:
        yield from pool.map(_call, [(fn, item, params) for item in items])
