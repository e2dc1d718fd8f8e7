"""The stage registry: stages in declaration order, sorted by their data dependencies."""

from __future__ import annotations

import importlib

from bcnav_pipeline.config import Params
from bcnav_pipeline.pipeline.stage import Stage, StageModuleError, UnknownStageError, path_covers


class Registry:
    """Stages in declaration order; :meth:`ordered` sorts them by data dependencies."""

    def __init__(self, stages: list[Stage] | None = None) -> None:
        self._stages: dict[str, Stage] = {}
        for stage in stages or []:
            self.register(stage)

    @classmethod
    def from_modules(cls, module_names: list[str]) -> Registry:
        """The stages of the named modules, in order; each module defines ``STAGE`` or ``STAGES``."""
        registry = cls()
        for module_name in module_names:
            try:
                module = importlib.import_module(module_name)
            except ModuleNotFoundError as exc:
                if exc.name is None or not module_name.startswith(exc.name):
                    raise  # a module the stage imports is missing: a broken install, not bad input
                raise StageModuleError(f"cannot import stage module {module_name}: {exc}") from None
            except SyntaxError as exc:
                raise StageModuleError(
                    f"{exc.filename}:{exc.lineno}: stage module {module_name} is not valid Python: {exc.msg}"
                ) from None
            found = getattr(module, "STAGES", None) or [getattr(module, "STAGE", None)]
            if not found or found[0] is None:
                raise StageModuleError(f"stage module {module_name} defines neither STAGE nor STAGES")
            for stage in found:
                registry.register(stage)
        return registry

    def register(self, stage: Stage) -> Stage:
        if stage.name in self._stages:
            raise ValueError(f"stage {stage.name!r} is registered twice")
        if stage.name == "all":
            raise ValueError("'all' is reserved")
        self._stages[stage.name] = stage
        return stage

    def names(self) -> list[str]:
        return list(self._stages)

    def get(self, name: str) -> Stage:
        if name not in self._stages:
            known = ", ".join(self._stages) or "none"
            raise UnknownStageError(f"unknown stage {name!r}; registered stages: {known}")
        return self._stages[name]

    def producers(self, params: Params) -> dict[str, str]:
        """Output path -> name of the stage that writes it."""
        out: dict[str, str] = {}
        for stage in self._stages.values():
            for path in stage.outputs(params):
                if path in out:
                    raise ValueError(f"{path} is an output of both {out[path]} and {stage.name}")
                out[path] = stage.name
        return out

    def upstream(self, name: str, params: Params) -> list[str]:
        producers = self.producers(params)
        stage = self.get(name)
        found = []
        for path in stage.inputs(params):
            for out_path, producer in producers.items():
                if producer != name and path_covers(out_path, path) and producer not in found:
                    found.append(producer)
        return found

    def ordered(self, params: Params) -> list[Stage]:
        """Topological order over inputs/outputs, ties broken by declaration order."""
        deps = {name: set(self.upstream(name, params)) for name in self._stages}
        order: list[str] = []
        remaining = list(self._stages)
        while remaining:
            ready = [n for n in remaining if deps[n] <= set(order)]
            if not ready:
                raise ValueError(f"stages form a cycle: {', '.join(remaining)}")
            order.append(ready[0])
            remaining.remove(ready[0])
        return [self._stages[n] for n in order]

    def downstream(self, names: set[str], params: Params) -> set[str]:
        """``names`` and every stage that (transitively) reads what they write."""
        closure = set(names)
        for stage in self.ordered(params):
            if set(self.upstream(stage.name, params)) & closure:
                closure.add(stage.name)
        return closure
