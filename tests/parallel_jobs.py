"""Job functions for the fan-out tests, in a module light enough for spawned workers to import
quickly (pickled jobs name their function by module)."""

from __future__ import annotations

from bcnav_pipeline.parallel import report_progress


class CorruptInput(ValueError):
    """Stands for an input error a stage turns into exit code 2."""


def square_after_ticks(n: int) -> int:
    for _ in range(n):
        report_progress(1)
    return n * n


def fail_on(bad: int, n: int) -> int:
    if n == bad:
        raise CorruptInput(f"job {n}: corrupt input")
    return n
