"""Benchmarks: each module named in :data:`BENCHMARKS` has ``main(argv=None)`` that prints
figures and asserts nothing (``bcnav bench <name>``); other modules here are their helpers."""

BENCHMARKS = ("baselines", "data", "evaluate", "nav", "sim", "train")
