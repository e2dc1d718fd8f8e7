"""numba as an optional accelerator: ``njit`` compiles when numba is installed, else it returns
the function unchanged (the same code then runs as plain Python); ``AVAILABLE`` says which.

Callers with a separate numpy reference path (the DWA kernel, the goal map, the hand-written
training steps) check ``AVAILABLE`` and use the reference when numba is missing.
"""

from __future__ import annotations

try:
    from numba import njit

    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised only without numba
    AVAILABLE = False

    def njit(*_args, **_kwargs):  # type: ignore[no-redef]
        def wrap(fn):
            return fn

        return wrap

__all__ = ["AVAILABLE", "njit"]
