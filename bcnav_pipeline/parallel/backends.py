"""The three places jobs can run: this process, a spawn process pool, a Ray cluster.

Each backend turns ``(fn, jobs, submission order)`` into ``(job index, result)`` pairs as the
jobs finish, raising the first job error as the job raised it. :class:`~.job_runner.JobRunner`
picks the backend and puts results back in job order.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import queue as queue_module
from collections.abc import Callable, Iterator, Sequence
from concurrent import futures
from typing import Any

from bcnav_pipeline import portability
from bcnav_pipeline.parallel.progress import call_with_sink, progress_sink

logger = logging.getLogger(__name__)

#: How often a waiting caller drains the progress queue [s].
PROGRESS_POLL_S = 0.2

Completions = Iterator[tuple[int, Any]]
ProgressCallback = Callable[[int], Any] | None


class ExecutorError(ValueError):
    """The executor cannot be used as configured (unknown name, Ray missing or unreachable)."""


class InProcess:
    """Jobs one after the other in this process, in job order (submission order is moot)."""

    def completions(self, fn: Callable[[Any], Any], jobs: Sequence[Any], order: list[int],
                    on_progress: ProgressCallback) -> Completions:
        for index in range(len(jobs)):
            with progress_sink(on_progress):
                result = fn(jobs[index])
            yield index, result

    def close(self) -> None:
        pass


class ProcessPool:
    """A spawn process pool of ``workers`` processes, started at the first call and reused by
    later ones until :meth:`close` (worker processes keep their caches between calls)."""

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._pool: futures.ProcessPoolExecutor | None = None

    def _executor(self) -> futures.ProcessPoolExecutor:
        if self._pool is None:
            self._pool = futures.ProcessPoolExecutor(
                max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"))
        return self._pool

    def completions(self, fn: Callable[[Any], Any], jobs: Sequence[Any], order: list[int],
                    on_progress: ProgressCallback) -> Completions:
        manager = multiprocessing.get_context("spawn").Manager() if on_progress else None
        progress = manager.Queue() if manager is not None else None
        pool = self._executor()
        pending = {pool.submit(call_with_sink, fn, jobs[i], progress): i for i in order}
        try:
            while pending:
                done, _ = futures.wait(pending, timeout=PROGRESS_POLL_S if progress else None,
                                       return_when=futures.FIRST_COMPLETED)
                _drain_local(progress, on_progress)
                for future in sorted(done, key=pending.__getitem__):
                    index = pending.pop(future)
                    yield index, future.result()
            _drain_local(progress, on_progress)
        finally:
            for future in pending:
                future.cancel()
            if manager is not None:
                manager.shutdown()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _drain_local(progress: Any | None, on_progress: ProgressCallback) -> None:
    if progress is None or on_progress is None:
        return
    amount = 0
    while True:
        try:
            amount += progress.get_nowait()
        except queue_module.Empty:
            break
    if amount:
        on_progress(amount)


class RayCluster:
    """Ray tasks of one CPU each, on the cluster at ``address`` (None: a local instance,
    started here and shut down by :meth:`close`; an instance this process already started is
    used as it is)."""

    def __init__(self, address: str | None) -> None:
        try:
            import ray
        except ImportError as exc:
            raise ExecutorError(
                "parallel.executor is 'ray' but ray is not installed (pip install 'ray[default]')"
            ) from exc
        self._ray = ray
        self._started = False
        if not ray.is_initialized():
            try:
                ray.init(address=address, include_dashboard=False, log_to_driver=False,
                         runtime_env={"env_vars": {"PYTHONPATH": os.environ.get("PYTHONPATH", ""),
                                                           **portability.worker_environment()}})
            except ConnectionError as exc:
                raise ExecutorError(f"parallel.ray_address {address!r}: {exc}") from exc
            self._started = True
        self._remote = ray.remote(num_cpus=1)(call_with_sink)

    def completions(self, fn: Callable[[Any], Any], jobs: Sequence[Any], order: list[int],
                    on_progress: ProgressCallback) -> Completions:
        ray = self._ray
        progress = None
        if on_progress is not None:
            from ray.util.queue import Queue

            progress = Queue(actor_options={"num_cpus": 0})
        pending = {self._remote.remote(fn, jobs[i], progress): i for i in order}
        try:
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1,
                                    timeout=PROGRESS_POLL_S if progress else None)
                self._drain(progress, on_progress)
                for ref in sorted(ready, key=pending.__getitem__):
                    index = pending.pop(ref)
                    try:
                        result = ray.get(ref)
                    except ray.exceptions.RayTaskError as exc:
                        raise _original_error(exc) from exc
                    yield index, result
            self._drain(progress, on_progress)
        finally:
            for ref in pending:
                ray.cancel(ref)
            if progress is not None:
                progress.shutdown()

    @staticmethod
    def _drain(progress: Any | None, on_progress: ProgressCallback) -> None:
        if progress is None or on_progress is None:
            return
        items = progress.get_nowait_batch(progress.qsize()) if progress.qsize() else []
        if items:
            on_progress(sum(items))

    def close(self) -> None:
        if self._started:
            self._ray.shutdown()
            self._started = False


def _original_error(exc: Any) -> BaseException:
    """The exception a Ray task raised, as its own type (Ray wraps it in a RayTaskError)."""
    from ray.exceptions import RayError

    cause = getattr(exc, "cause", None)
    if isinstance(cause, BaseException) and not isinstance(cause, RayError):
        return cause
    return exc
