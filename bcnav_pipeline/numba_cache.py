"""numba's on-disk cache for compiled functions that call compiled functions of other modules.

numba keys a cached function on its own source file only: a function that calls a compiled
function of another module keeps, in its cache, a copy of the callee as it was, even after the
callee's module changed. :func:`njit_cached` also keys the cache on the sources of the modules
named, so such a function compiles once per change, not once per process.
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from pathlib import Path
from types import ModuleType
from typing import Any

from numba import njit


def njit_cached(*callee_modules: ModuleType) -> Callable[[Callable[..., Any]], Any]:
    """``numba.njit(cache=True, nogil=True)`` for a function whose compiled callees (direct or
    not) live in ``callee_modules``. numba names a function's cache files after its qualified
    name, so the name gets a digest of the modules' sources: an edit to one of them gives the
    function new cache files (the old ones are never read again)."""
    digest = hashlib.sha256()
    for module in callee_modules:
        digest.update(Path(module.__file__ or "").read_bytes())

    def decorate(fn: Callable[..., Any]) -> Any:
        fn.__qualname__ = f"{fn.__qualname__}_{digest.hexdigest()[:16]}"
        return njit(cache=True, nogil=True)(fn)

    return decorate
