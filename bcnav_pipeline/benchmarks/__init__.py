"""Benchmarks: each module has ``main(argv=None)`` that prints figures and asserts nothing."""
