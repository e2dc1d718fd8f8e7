"""Work units of the ingest stage: scripting a demo, re-simulating a recording. The stage fans
them out with :mod:`bcnav_pipeline.parallel`; each process builds its simulator and navigation
stack once per world (:mod:`bcnav_pipeline.parallel.world_cache`).

Which scripted demonstrations a suite gets (:func:`script_jobs`): ``ingest.demos_per_task`` for
each ``human`` task of the train world and ``ingest.eval_demos_per_task`` for each ``eval`` task
of the train and the test world. Demo k of task T in world W uses the seed
``(ingest.seed * 1_000_003 + crc32("W/T/k")) % 2**31`` (attempt a adds a), so adding a task or
a demo leaves the others unchanged.
"""

from __future__ import annotations

import logging
import zlib
from dataclasses import dataclass

from bcnav_pipeline.config import Params, SuiteParams
from bcnav_pipeline.data.episode import Episode
from bcnav_pipeline.demos.ingest import recording_to_episode
from bcnav_pipeline.demos.recording import Recording
from bcnav_pipeline.demos.scripted import scripted_demo
from bcnav_pipeline.parallel.world_cache import cached_nav_stack, cached_simulation
from bcnav_pipeline.worlds.loader import load_world

logger = logging.getLogger(__name__)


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


def script_jobs(suite: SuiteParams, params: Params,
                kinds: tuple[str, ...] = ("human", "eval")) -> list[ScriptJob]:
    """The scripted demonstrations of one suite's tasks of ``kinds``, human tasks first
    (module docstring)."""
    ingest = params.ingest
    jobs: list[ScriptJob] = []
    wanted = [(suite.train_world, "human", ingest.demos_per_task)]
    wanted += [(suite.train_world, "eval", ingest.eval_demos_per_task)]
    if suite.test_world != suite.train_world:
        wanted += [(suite.test_world, "eval", ingest.eval_demos_per_task)]
    for world_name, kind, count in [w for w in wanted if w[1] in kinds]:
        world = load_world(world_name, robot=params.sim.robot)
        for task_id in sorted(world.tasks_of_kind(kind)):
            for k in range(count):
                jobs.append(ScriptJob(world_name, task_id, k,
                                      demo_seed(ingest.seed, world_name, task_id, k)))
    return jobs


def run_script_job(job: ScriptJob, params: Params) -> Recording:
    """Drive one scripted demonstration in the simulator."""
    router = cached_nav_stack(job.world, params.nav, params.sim).global_planner
    rec = scripted_demo(
        cached_simulation(job.world, params.sim), router, load_world(job.world, robot=params.sim.robot), job.task_id,
        params.ingest.scripted, params.sim.robot, params.sim.control_rate_hz,
        params.sim.semantic.max_range_m, job.seed,
    )
    return rec.with_(origin=f"{job.world}/{job.task_id}/demo_{job.index:02d}.csv")


def run_episode_job(rec: Recording, params: Params) -> Episode:
    """Re-simulate one validated recording into a raw episode."""
    return recording_to_episode(rec, load_world(rec.world, robot=params.sim.robot),
                                cached_simulation(rec.world, params.sim), params.sim.control_rate_hz)
