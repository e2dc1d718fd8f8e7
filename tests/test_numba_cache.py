"""numba_cache.njit_cached: a cached compiled function's cache follows its callees' sources."""

from __future__ import annotations

import importlib.util
import sys


def _module_from(path, monkeypatch):
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    monkeypatch.setitem(sys.modules, path.stem, module)
    spec.loader.exec_module(module)
    return module


def test_the_cache_name_follows_the_callee_sources(tmp_path, monkeypatch):
    from bcnav_pipeline.numba_cache import njit_cached

    callee = tmp_path / "bcnav_test_callee.py"
    callee.write_text("from numba import njit\n\n\n@njit\ndef twice(x):\n    return 2 * x\n")
    module = _module_from(callee, monkeypatch)
    names = []
    for source in (callee.read_text(), callee.read_text().replace("2 * x", "3 * x")):
        callee.write_text(source)

        def caller(x):
            return module.twice(x) + 1

        compiled = njit_cached(module)(caller)
        names.append(compiled.py_func.__qualname__)
        assert compiled(2) == 5  # (the module object keeps its first definition)
    assert names[0] != names[1]
    assert all(name.split(".")[-1].startswith("caller_") for name in names)
