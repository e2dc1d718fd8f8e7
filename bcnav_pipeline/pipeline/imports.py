"""Which files of the package a stage's code depends on, found by reading the source (``ast``).

The rule (a stage's *code files*):

1. The stage's own module file.
2. Every module of the ``bcnav_pipeline`` package that a code file imports, directly or through
   other package modules: ``import a.b``, ``from a import b``, relative imports, imports inside
   functions (lazy imports), and string constants that name a package module, such as the
   method registry's ``"bcnav_pipeline.policies.bc.modeling_bc:BCModel"`` (also when built from
   module-level string constants in an f-string or with ``+``). Imports under
   ``if TYPE_CHECKING:`` do not run and do not count.
3. The ``__init__.py`` of every package above a reached module (Python runs them on import).
4. Package data: the non-Python files in the folder of every reached module and in that
   folder's sub-folders that are not packages themselves (e.g. ``worlds/builtin/*.yaml``,
   report templates and CSS), ``__pycache__`` and hidden files aside.
5. Left out: the machinery that runs stages without computing any of their bytes, that is the
   ``bcnav_pipeline.pipeline`` package and the stage list ``bcnav_pipeline/stages/__init__.py``.
   Editing them decides what runs, not what a stage writes.

Nothing is imported to find these files, so the answer does not depend on what happens to be
loaded in the process. Parsed files are cached per process, keyed by path, size and mtime.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import importlib.util
import os
import re
from pathlib import Path

PACKAGE = "bcnav_pipeline"
#: Module names (and their submodules) that are never part of a stage's code version.
MACHINERY_PACKAGES = ("bcnav_pipeline.pipeline",)
#: Module names (exactly these, not their submodules) left out for the same reason.
MACHINERY_MODULES = ("bcnav_pipeline.stages",)

_MODULE_REFERENCE = re.compile(r"[A-Za-z_]\w*(\.[A-Za-z_]\w*)+(:[A-Za-z_]\w*)?")
_SKIPPED_DIRS = ("__pycache__",)


class CodeGraphError(Exception):
    """A stage module that cannot be found or a reached file that cannot be parsed."""


@dataclasses.dataclass(frozen=True)
class _Module:
    name: str
    path: Path
    is_package: bool


def package_dir() -> Path:
    """The folder of the installed ``bcnav_pipeline`` package (found without importing it)."""
    return Path(__file__).resolve().parents[1]


class CodeGraph:
    """The static import graph of the package whose folder is ``folder`` (named ``package``)."""

    def __init__(self, folder: Path, package: str = PACKAGE) -> None:
        self.package = package
        self.folder = Path(folder).resolve()
        self._found: dict[str, _Module | None] = {}
        self._reached_cache: dict[str, tuple[_Module, ...]] = {}

    def find(self, name: str) -> _Module | None:
        """The package module ``name`` (a dotted name inside the package), or None."""
        if name not in self._found:
            self._found[name] = self._find(name)
        return self._found[name]

    def _find(self, name: str) -> _Module | None:
        parts = name.split(".")
        if parts[0] != self.package:
            return None
        base = self.folder.joinpath(*parts[1:])
        if (base / "__init__.py").is_file():
            return _Module(name, base / "__init__.py", True)
        if len(parts) > 1 and base.with_suffix(".py").is_file():
            return _Module(name, base.with_suffix(".py"), False)
        return None

    def code_files(self, module_name: str) -> list[Path]:
        """The code files of stage module ``module_name`` (the rule in the module docstring)."""
        root = self.find(module_name) or _outside_module(module_name)
        seen: dict[str, _Module] = {}
        pending = [root, *(m for m in self._reached(module_name)[1:] if not self._is_machinery(m.name))]
        while pending:
            module = pending.pop()
            if module.name in seen:
                continue
            seen[module.name] = module
            for name in _imported_names(module.path, module.name, module.is_package):
                for candidate in self._reached(name):
                    if candidate.name not in seen and not self._is_machinery(candidate.name):
                        pending.append(candidate)
        files = {m.path for m in seen.values()}
        for folder in {m.path.parent for m in seen.values() if m.path.is_relative_to(self.folder)}:
            files.update(_data_files(folder))
        return sorted(files)

    def _reached(self, name: str) -> tuple[_Module, ...]:
        """The module ``name`` names (an attribute reference resolves to its module) and the
        packages above it."""
        if name not in self._reached_cache:
            self._reached_cache[name] = tuple(self._resolve(name))
        return self._reached_cache[name]

    def _resolve(self, name: str) -> list[_Module]:
        parts = name.split(".")
        if parts[0] != self.package:
            return []
        found = []
        deepest = None
        for end in range(len(parts), 0, -1):
            deepest = self.find(".".join(parts[:end]))
            if deepest is not None:
                break
        if deepest is None:
            return []
        found.append(deepest)
        depth = deepest.name.count(".")
        for end in range(depth, 0, -1):
            parent = self.find(".".join(parts[:end]))
            if parent is not None:
                found.append(parent)
        return found

    def _is_machinery(self, name: str) -> bool:
        return name in MACHINERY_MODULES or any(
            name == pkg or name.startswith(pkg + ".") for pkg in MACHINERY_PACKAGES
        )


def _outside_module(module_name: str) -> _Module:
    """A stage module outside the package (a plugin): found on ``sys.path`` without importing
    it (its parent package, if any, is imported by ``find_spec``)."""
    try:
        spec = importlib.util.find_spec(module_name)
    except (ImportError, ValueError) as exc:
        raise CodeGraphError(f"stage module {module_name} not found: {exc}") from None
    if spec is None or spec.origin is None or not spec.origin.endswith(".py"):
        raise CodeGraphError(f"stage module {module_name} not found as a Python source file")
    return _Module(module_name, Path(spec.origin).resolve(), bool(spec.submodule_search_locations))


def _data_files(folder: Path) -> list[Path]:
    """Non-Python files of ``folder`` and of its sub-folders that are not packages."""
    found = []
    for entry in sorted(folder.iterdir()):
        if entry.name.startswith(".") or entry.name in _SKIPPED_DIRS:
            continue
        if entry.is_dir():
            if not (entry / "__init__.py").exists():
                found += [p for p in entry.rglob("*") if p.is_file() and _is_data(p, entry)]
        elif entry.suffix not in (".py", ".pyc"):
            found.append(entry)
    return found


def _is_data(path: Path, top: Path) -> bool:
    rel_parts = path.relative_to(top).parts
    return path.suffix not in (".py", ".pyc") and not any(
        part.startswith(".") or part in _SKIPPED_DIRS for part in rel_parts
    )


def _imported_names(path: Path, module_name: str, is_package: bool) -> frozenset[str]:
    stat = os.stat(path)
    return _parse_imports(str(path), stat.st_size, stat.st_mtime_ns, module_name, is_package)


@functools.lru_cache(maxsize=4096)
def _parse_imports(
    path: str, size: int, mtime_ns: int, module_name: str, is_package: bool
) -> frozenset[str]:
    """Dotted names a module imports or names in string constants (size/mtime key the cache)."""
    try:
        tree = ast.parse(Path(path).read_bytes(), filename=path)
    except (SyntaxError, ValueError, OSError) as exc:
        raise CodeGraphError(f"{path}: cannot read its imports: {exc}") from None
    package = module_name if is_package else module_name.rpartition(".")[0]
    collector = _ImportCollector(package, _string_constants(tree))
    collector.visit(tree)
    return frozenset(collector.names)


def _string_constants(tree: ast.Module) -> dict[str, str]:
    """Module-level ``NAME = "text"`` assignments (for folding f-strings that use them)."""
    constants: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.value, ast.Constant):
            if isinstance(node.value.value, str):
                for target in node.targets:
                    if isinstance(target, ast.Name):
                        constants[target.id] = node.value.value
    return constants


class _ImportCollector(ast.NodeVisitor):
    def __init__(self, package: str, constants: dict[str, str]) -> None:
        self.package = package
        self.constants = constants
        self.names: set[str] = set()

    def visit_If(self, node: ast.If) -> None:
        if _is_type_checking(node.test):
            for child in node.orelse:
                self.visit(child)
            return
        self.generic_visit(node)

    def visit_Import(self, node: ast.Import) -> None:
        self.names.update(alias.name for alias in node.names)

    def visit_ImportFrom(self, node: ast.ImportFrom) -> None:
        base = self._absolute(node.module, node.level)
        if base is None:
            return
        self.names.add(base)
        self.names.update(f"{base}.{alias.name}" for alias in node.names if alias.name != "*")

    def visit_Constant(self, node: ast.Constant) -> None:
        if isinstance(node.value, str):
            self._add_reference(node.value)

    def visit_JoinedStr(self, node: ast.JoinedStr) -> None:
        text = self._fold(node)
        if text is not None:
            self._add_reference(text)
        self.generic_visit(node)

    def visit_BinOp(self, node: ast.BinOp) -> None:
        text = self._fold(node)
        if text is not None:
            self._add_reference(text)
        self.generic_visit(node)

    def _add_reference(self, text: str) -> None:
        if _MODULE_REFERENCE.fullmatch(text):
            self.names.add(text.partition(":")[0])

    def _fold(self, node: ast.AST) -> str | None:
        """The value of a string expression built from literals and module-level constants."""
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            return node.value
        if isinstance(node, ast.Name):
            return self.constants.get(node.id)
        if isinstance(node, ast.FormattedValue) and node.format_spec is None and node.conversion == -1:
            return self._fold(node.value)
        if isinstance(node, ast.JoinedStr):
            parts = [self._fold(value) for value in node.values]
            return None if any(p is None for p in parts) else "".join(parts)  # type: ignore[arg-type]
        if isinstance(node, ast.BinOp) and isinstance(node.op, ast.Add):
            left, right = self._fold(node.left), self._fold(node.right)
            return None if left is None or right is None else left + right
        return None

    def _absolute(self, module: str | None, level: int) -> str | None:
        if level == 0:
            return module
        parts = self.package.split(".") if self.package else []
        if level - 1 > len(parts):
            return None
        base = parts[: len(parts) - (level - 1)]
        return ".".join([*base, *([module] if module else [])]) or None


def _is_type_checking(test: ast.expr) -> bool:
    if isinstance(test, ast.Name):
        return test.id == "TYPE_CHECKING"
    return isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"


@functools.lru_cache(maxsize=8)
def code_graph(folder: Path | None = None) -> CodeGraph:
    """The graph of the installed package, or of a copy of it in ``folder``."""
    return CodeGraph(folder or package_dir())
