"""Portable results: pin the CPU kernels torch, MKL, OpenBLAS, numba and numpy dispatch to.

Each of these libraries picks its kernels by the CPU it runs on: AVX-512 kernels add 16 lanes
at a time where AVX2 kernels add 8, MKL runs other code on AMD than on Intel, numba compiles
for the host CPU. The sums then round differently, and over thousands of training steps the
trained weights of one seed drift apart from one machine to the next. Pinned here, to one level
that every x86-64 CPU with AVX2 and FMA runs (``x86-64-v3``: Intel since Haswell, 2013; AMD
since Excavator and every Zen):

* torch's ATen kernels: ``ATEN_CPU_CAPABILITY=avx2`` (else AVX-512 kernels where present);
* MKL, torch's matrix products: ``MKL_CBWR=COMPATIBLE``, the one MKL code branch that gives
  the same results on Intel and AMD (else a branch per CPU and vendor);
* OpenBLAS (numpy, scipy, the numba kernels' ``np.dot``): ``OPENBLAS_CORETYPE=Haswell`` (else
  SkylakeX kernels on AVX-512 CPUs) and ``OPENBLAS_NUM_THREADS=1`` (else split by core count);
* numba: ``NUMBA_CPU_NAME=x86-64-v3`` with ``NUMBA_CPU_FEATURES=""`` (else code for the host
  CPU, whose vector width decides how the ``fastmath`` loops reassociate their sums);
* numpy's dispatched loops: ``NPY_DISABLE_CPU_FEATURES`` lists the AVX-512 targets (else
  AVX-512 loops, SVML-derived for transcendental functions, with other last bits).

Not pinned, because they are already the same on every such CPU: glibc's libm picks its FMA
variants on every CPU with FMA and AVX2 (it has no AVX-512 variants; a CPU without FMA gets
others, which is why the level excludes those CPUs); oneDNN is switched off wherever models
compute (``training/loop.py``, ``evaluation/worker.py``); torch's thread counts come from params;
numba's ``fastmath`` and ``error_model`` are compile options written in the code, so with the
target pinned they give the same machine code everywhere.

The settings are environment variables the libraries read when they load, so :func:`apply`
runs when ``bcnav_pipeline`` is imported (the ``bcnav`` entry point, ``python -m``, every
spawned worker), before numpy, torch or numba load; spawned workers inherit the environment and
Ray workers get it from :func:`worker_environment`. :func:`require` (called where training and
evaluation jobs run) checks what is really in effect and raises :class:`PortabilityError`
rather than let a job run unpinned; :func:`describe` reports the CPU and the levels for
``run.json``. ``BCNAV_PORTABILITY=native`` leaves the libraries to pick by CPU (faster; results
then depend on the CPU; recorded as such).
"""

from __future__ import annotations

import ctypes
import os
import platform
import sys
from typing import Any

LEVEL = "x86-64-v3"
"""The instruction-set level every pinned library runs at."""
NATIVE = "native"
MODE_VARIABLE = "BCNAV_PORTABILITY"
"""Environment variable choosing the mode: ``x86-64-v3`` (default) or ``native``."""

NUMPY_DISABLED = ("AVX512F", "AVX512CD", "AVX512_KNL", "AVX512_KNM", "AVX512_SKX",
                  "AVX512_CLX", "AVX512_CNL", "AVX512_ICL")
"""numpy's dispatch targets above the level (numpy 2.x x86 builds; a name a build does not
know makes numpy warn, and a target a newer build adds is caught by :func:`require`)."""
NUMPY_ALLOWED = ("SSE", "SSE2", "SSE3", "SSSE3", "SSE41", "POPCNT", "SSE42", "AVX", "F16C",
                 "FMA3", "AVX2")
OPENBLAS_CORE = "Haswell"

PINNED_ENVIRONMENT: dict[str, str] = {
    "ATEN_CPU_CAPABILITY": "avx2",
    "MKL_CBWR": "COMPATIBLE",
    "OPENBLAS_CORETYPE": OPENBLAS_CORE,
    "OPENBLAS_NUM_THREADS": "1",
    "NUMBA_CPU_NAME": LEVEL,
    "NUMBA_CPU_FEATURES": "",
    "NPY_DISABLE_CPU_FEATURES": " ".join(NUMPY_DISABLED),
}
"""What :func:`apply` puts into the environment (it replaces values already there)."""

REQUIRED_CPU_FLAGS = ("sse4_2", "ssse3", "popcnt", "cx16", "avx", "avx2", "fma", "bmi1", "bmi2",
                      "f16c", "abm", "movbe", "xsave")
"""``/proc/cpuinfo`` flags of the level (``abm`` is LZCNT)."""
REPORTED_CPU_FLAGS = (*REQUIRED_CPU_FLAGS, "fma4", "avx512f", "avx512bw", "avx512vl", "avx512dq",
                      "avx512cd", "avx512_vnni", "avx512_bf16", "avx512_fp16", "amx_tile")

_LOADERS = ("numpy", "torch", "numba", "scipy", "llvmlite")
"""Modules that read the settings when they load."""
_GLIBC_PINS = ("-AVX2", "-FMA", "-AVX2_Usable", "-FMA_Usable")
"""``GLIBC_TUNABLES`` hwcaps masks that would move glibc's libm off its FMA variants."""


class PortabilityError(RuntimeError):
    """The CPU or the process cannot give portable results (and the mode asks for them)."""


def mode() -> str:
    """``x86-64-v3`` (pinned, the default) or ``native`` (from ``BCNAV_PORTABILITY``)."""
    value = os.environ.get(MODE_VARIABLE, LEVEL).strip() or LEVEL
    if value not in (LEVEL, NATIVE):
        raise PortabilityError(f"{MODE_VARIABLE}={value!r}: expected {LEVEL!r} or {NATIVE!r}")
    return value


def apply() -> bool:
    """Put :data:`PINNED_ENVIRONMENT` into ``os.environ`` unless the mode is native; True when
    the environment holds it afterwards.

    Changes nothing (and returns False) when a setting differs and a library that reads it has
    already loaded: it would not take effect, and :func:`require` then says so where a job runs.
    """
    try:
        if mode() == NATIVE:
            return False
    except PortabilityError:  # a misspelt mode: require() says so where a job runs
        return False
    missing = {k: v for k, v in PINNED_ENVIRONMENT.items() if os.environ.get(k) != v}
    if missing and loaded_libraries():
        return False
    os.environ.update(missing)
    return True


def loaded_libraries() -> list[str]:
    return [name for name in _LOADERS if name in sys.modules]


def worker_environment() -> dict[str, str]:
    """Environment variables a worker started elsewhere (a Ray worker) needs to run as this
    process does: the pinned settings and the mode, or only the mode when native."""
    if mode() == NATIVE:
        return {MODE_VARIABLE: NATIVE}
    return {MODE_VARIABLE: LEVEL, **PINNED_ENVIRONMENT}


def require() -> None:
    """Raise :class:`PortabilityError` unless this process runs pinned (or the mode is native):
    an x86-64-v3 CPU, the settings in the environment, and what the loaded libraries really
    use (torch's capability, numba's target, numpy's loops, OpenBLAS's kernels) at the level."""
    if mode() == NATIVE:
        return
    problems = cpu_problems() + environment_problems() + library_problems()
    if problems:
        raise PortabilityError(
            f"not running pinned to {LEVEL} ({'; '.join(problems)}); results would depend on "
            f"this CPU. Start through `bcnav` or import bcnav_pipeline before numpy, torch and "
            f"numba, or set {MODE_VARIABLE}={NATIVE} to accept CPU-dependent results")


def cpu_problems() -> list[str]:
    """Why this CPU (or the glibc tunables) cannot run the level; empty when it can."""
    machine = platform.machine().lower()
    if machine not in ("x86_64", "amd64"):
        return [f"the CPU is {machine}, not x86-64"]
    flags = set(cpu_info().get("flags", "").split())
    problems = []
    if flags:  # no /proc/cpuinfo (not Linux): torch's capability check below still applies
        lacking = [flag for flag in REQUIRED_CPU_FLAGS if flag not in flags]
        if lacking:
            problems.append(f"the CPU lacks {', '.join(lacking)}")
    tunables = os.environ.get("GLIBC_TUNABLES", "")
    masked = [pin for pin in _GLIBC_PINS if pin in tunables.replace(",", " ").replace("=", " ").split()]
    if masked:
        problems.append(f"GLIBC_TUNABLES masks {', '.join(masked)} (glibc's libm would leave its "
                        "FMA variants)")
    return problems


def environment_problems() -> list[str]:
    wrong = [f"{key}={value!r}" for key, value in PINNED_ENVIRONMENT.items()
             if os.environ.get(key) != value]
    return [f"the environment lacks {', '.join(wrong)}"] if wrong else []


def library_problems() -> list[str]:
    """Mismatches between what the loaded libraries use and the level."""
    state = library_state()
    problems = []
    torch_state = state.get("torch")
    if torch_state and torch_state["cpu_capability"] != "AVX2":
        problems.append(f"torch dispatches to {torch_state['cpu_capability']}")
    numba_state = state.get("numba")
    if numba_state and (numba_state["target_cpu"], numba_state["target_features"]) != (LEVEL, ""):
        problems.append(f"numba compiles for {numba_state['target_cpu']} "
                        f"{numba_state['target_features']!r}".rstrip())
    numpy_state = state.get("numpy")
    if numpy_state:
        above = [f for f in numpy_state["dispatch_enabled"] if f not in NUMPY_ALLOWED]
        if above:
            problems.append(f"numpy dispatches to {', '.join(above)}")
    for library, core in state.get("openblas", {}).items():
        if core.lower() != OPENBLAS_CORE.lower():
            problems.append(f"{library} runs {core} kernels")
    return problems


def library_state() -> dict[str, Any]:
    """What the libraries loaded in this process dispatch to (a library not loaded is left out;
    none is imported here)."""
    state: dict[str, Any] = {}
    if "torch" in sys.modules:
        torch = sys.modules["torch"]
        state["torch"] = {
            "version": torch.__version__,
            "cpu_capability": torch.backends.cpu.get_cpu_capability(),
            "mkldnn_enabled": bool(torch.backends.mkldnn.enabled),
            "num_threads": torch.get_num_threads(),
        }
    if "numba" in sys.modules:
        numba = sys.modules["numba"]
        from llvmlite import binding

        state["numba"] = {
            "version": numba.__version__,
            "target_cpu": numba.config.CPU_NAME or binding.get_host_cpu_name(),
            "target_features": numba.config.CPU_FEATURES
            if numba.config.CPU_FEATURES is not None else "host",
            "host_cpu": binding.get_host_cpu_name(),
        }
    if "numpy" in sys.modules:
        try:
            from numpy._core import _multiarray_umath as umath
        except ImportError:  # numpy 1.x
            from numpy.core import _multiarray_umath as umath

        features = umath.__cpu_features__
        state["numpy"] = {
            "version": sys.modules["numpy"].__version__,
            "baseline": list(umath.__cpu_baseline__),
            "dispatch_enabled": [f for f in umath.__cpu_dispatch__ if features.get(f)],
        }
    openblas = _openblas_cores()
    if openblas:
        state["openblas"] = openblas
    return state


def describe() -> dict[str, Any]:
    """The CPU, the mode and what each loaded library dispatches to (for ``run.json``)."""
    info = cpu_info()
    flags = set(info.get("flags", "").split())
    return {
        "mode": mode(),
        "cpu": {
            "model": info.get("model name"),
            "vendor": info.get("vendor_id"),
            "machine": platform.machine(),
            "logical_cores": os.cpu_count(),
            "flags": [flag for flag in REPORTED_CPU_FLAGS if flag in flags],
        },
        "environment": {key: os.environ.get(key) for key in (*PINNED_ENVIRONMENT, "GLIBC_TUNABLES")},
        "libraries": library_state(),
        "glibc": platform.libc_ver()[1] or None,
        "problems": [] if mode() == NATIVE else cpu_problems() + environment_problems()
        + library_problems(),
    }


def cpu_info() -> dict[str, str]:
    """The first processor's fields of ``/proc/cpuinfo`` (empty where there is none)."""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as handle:
            text = handle.read()
    except OSError:
        return {}
    fields: dict[str, str] = {}
    for line in text.split("\n\n", 1)[0].splitlines():
        key, _, value = line.partition(":")
        fields[key.strip()] = value.strip()
    return fields


def _openblas_cores() -> dict[str, str]:
    """OpenBLAS libraries mapped into this process -> the kernels they run (``get_corename``)."""
    try:
        with open("/proc/self/maps", encoding="utf-8", errors="replace") as handle:
            paths = {line.split()[-1] for line in handle if "openblas" in line.lower()}
    except OSError:
        return {}
    cores = {}
    for path in sorted(p for p in paths if p.startswith("/") and ".so" in p):
        try:
            library = ctypes.CDLL(path)
        except OSError:
            continue
        for symbol in ("scipy_openblas_get_corename64_", "scipy_openblas_get_corename",
                       "openblas_get_corename64_", "openblas_get_corename"):
            getter = getattr(library, symbol, None)
            if getter is not None:
                getter.restype = ctypes.c_char_p
                cores[os.path.basename(path)] = getter().decode().strip()
                break
    return cores
