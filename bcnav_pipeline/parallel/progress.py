"""Progress reported from inside a job, wherever it runs.

A job function calls :func:`report_progress` (say, once per finished epoch); the caller of the
fan-out receives the amounts through its ``on_progress`` callback. In the caller's process the
amount goes straight to the callback; in a worker process it goes through a queue that the
caller drains while it waits for results.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import Any

_sink: Callable[[int], Any] | None = None


def report_progress(amount: int = 1) -> None:
    """Tell the caller of the fan-out that ``amount`` units of work are done (no-op when no one
    listens)."""
    if _sink is not None:
        _sink(amount)


@contextmanager
def progress_sink(sink: Callable[[int], Any] | None) -> Iterator[None]:
    """Send :func:`report_progress` amounts to ``sink`` while the block runs."""
    global _sink
    previous, _sink = _sink, sink
    try:
        yield
    finally:
        _sink = previous


def call_with_sink[J, R](fn: Callable[[J], R], job: J, queue: Any | None) -> R:
    """``fn(job)`` with progress going to ``queue.put`` (a worker process's side)."""
    with progress_sink(queue.put if queue is not None else None):
        return fn(job)
