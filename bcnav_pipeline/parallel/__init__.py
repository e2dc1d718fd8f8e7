"""Fanning work out: every stage's work units run through this package.

Public API::

    from bcnav_pipeline.parallel import (
        JobRunner, run_jobs, longest_first, ExecutorError,     # job_runner.py, backends.py
        report_progress,                                        # progress.py (inside a job)
        ResultStore, map_resumable,                             # result_store.py (resuming)
        cached_simulation, cached_nav_stack, world_runtime,     # world_cache.py (per process)
        release_worlds,
    )

Executors (``params.parallel``): ``process`` (this process, or a spawn pool of the stage's
``workers``) and ``ray`` (a Ray cluster, ``ray_address``; a local instance when None). Ray is
imported only when it is used; pybullet only when a worker builds a simulation.
"""

from bcnav_pipeline.parallel.backends import ExecutorError
from bcnav_pipeline.parallel.job_runner import EXECUTORS, JobRunner, longest_first, run_jobs
from bcnav_pipeline.parallel.progress import report_progress
from bcnav_pipeline.parallel.result_store import ResultStore, map_resumable
from bcnav_pipeline.parallel.world_cache import (
    cached_nav_stack,
    cached_simulation,
    release_worlds,
    world_runtime,
)

__all__ = [
    "EXECUTORS",
    "ExecutorError",
    "JobRunner",
    "ResultStore",
    "cached_nav_stack",
    "cached_simulation",
    "longest_first",
    "map_resumable",
    "release_worlds",
    "report_progress",
    "run_jobs",
    "world_runtime",
]
