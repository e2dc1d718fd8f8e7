"""One way to fan out work: picklable jobs mapped over this process, a process pool, or Ray.

Example::

    from bcnav_pipeline.parallel import JobRunner

    with JobRunner("process", workers=2) as runner:
        results = runner.map(run_one_job, jobs, costs=[estimate(j) for j in jobs])

Whatever the executor and the number of workers, results come back in job order, so outputs
built from them are the same bytes; a job must therefore not depend on which process runs it
or on what that process ran before (seed it from the job). With ``costs``, jobs are submitted
longest first (ties in job order), which lets a pool's workers finish together. The first job
that raises stops the map: the remaining jobs are cancelled and the caller gets the job's
exception as the job raised it (a ``CheckpointError`` stays a ``CheckpointError``).

With ``executor="process"`` and one worker (or a single job) everything runs in this process;
with more workers a spawn pool of ``workers`` processes runs the jobs and is kept for the
runner's later calls. With ``executor="ray"`` every job is a one-CPU Ray task on the cluster at
``ray_address`` (None: a local instance); the cluster's CPUs, not ``workers``, set how many
run at once.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import Any, Literal, Self

from bcnav_pipeline.parallel.backends import ExecutorError, InProcess, ProcessPool, RayCluster

Executor = Literal["process", "ray"]
EXECUTORS: tuple[str, ...] = ("process", "ray")


def longest_first(costs: Sequence[float]) -> list[int]:
    """Job indices by decreasing cost, ties in job order."""
    return sorted(range(len(costs)), key=lambda i: -costs[i])


class JobRunner:
    """Maps jobs over the configured executor (module docstring); a context manager that
    releases its pool or Ray instance on exit."""

    def __init__(self, executor: str = "process", workers: int = 1,
                 ray_address: str | None = None) -> None:
        if executor not in EXECUTORS:
            raise ExecutorError(f"unknown executor {executor!r}; use 'process' or 'ray'")
        self.executor = executor
        self.workers = max(1, int(workers))
        self.ray_address = ray_address
        self._in_process = InProcess()
        self._pool: ProcessPool | None = None
        self._ray: RayCluster | None = None

    @classmethod
    def from_params(cls, parallel: Any, workers: int) -> JobRunner:
        """A runner for a ``config.ParallelParams`` section and a stage's worker count."""
        return cls(parallel.executor, workers, parallel.ray_address)

    def __enter__(self) -> Self:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Shut down the pool (waiting for running jobs) and a Ray instance started here."""
        for backend in (self._pool, self._ray):
            if backend is not None:
                backend.close()
        self._pool = self._ray = None

    def _backend(self, num_jobs: int) -> InProcess | ProcessPool | RayCluster:
        if self.executor == "ray":
            if self._ray is None:
                self._ray = RayCluster(self.ray_address)
            return self._ray
        if self.workers <= 1 or num_jobs <= 1:
            return self._in_process
        if self._pool is None:
            self._pool = ProcessPool(self.workers)
        return self._pool

    def imap[J, R](
        self,
        fn: Callable[[J], R],
        jobs: Sequence[J],
        *,
        costs: Sequence[float] | None = None,
        on_done: Callable[[int, R], Any] | None = None,
        on_progress: Callable[[int], Any] | None = None,
    ) -> Iterator[R]:
        """``fn(job)`` of every job, yielded in job order, each as soon as it and every job
        before it are done (the caller can use the first results while later jobs run).

        ``fn`` must be picklable (a module-level function, or a ``functools.partial`` of one).
        ``on_done(index, result)`` is called in this process as each job finishes, in finishing
        order (saving results as they arrive); ``on_progress(amount)`` receives what jobs pass
        to :func:`~bcnav_pipeline.parallel.progress.report_progress`."""
        if costs is not None and len(costs) != len(jobs):
            raise ValueError(f"{len(costs)} costs for {len(jobs)} jobs")
        if not jobs:
            return
        order = longest_first(costs) if costs is not None else list(range(len(jobs)))
        finished: dict[int, R] = {}
        next_index = 0
        backend = self._backend(len(jobs))
        for index, result in backend.completions(fn, jobs, order, on_progress):
            if on_done is not None:
                on_done(index, result)
            finished[index] = result
            while next_index in finished:
                yield finished.pop(next_index)
                next_index += 1

    def map[J, R](
        self,
        fn: Callable[[J], R],
        jobs: Sequence[J],
        *,
        costs: Sequence[float] | None = None,
        on_done: Callable[[int, R], Any] | None = None,
        on_progress: Callable[[int], Any] | None = None,
    ) -> list[R]:
        """All results of :meth:`imap`, in job order."""
        return list(self.imap(fn, jobs, costs=costs, on_done=on_done, on_progress=on_progress))


def run_jobs[J, R](
    fn: Callable[[J], R],
    jobs: Sequence[J],
    *,
    executor: str = "process",
    workers: int = 1,
    ray_address: str | None = None,
    costs: Sequence[float] | None = None,
    on_done: Callable[[int, R], Any] | None = None,
    on_progress: Callable[[int], Any] | None = None,
) -> list[R]:
    """One :meth:`JobRunner.map` on a runner opened and closed for it."""
    with JobRunner(executor, workers, ray_address) as runner:
        return runner.map(fn, jobs, costs=costs, on_done=on_done, on_progress=on_progress)
