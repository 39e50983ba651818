"""The package's architecture rules, checked on its source (docs/architecture.md).

- No import cycle between the package's modules, counting the imports inside
  functions too (a function-local import hides a cycle, it does not remove it).
- Imports inside functions only for optional or heavy third-party libraries
  (:data:`LAZY_ALLOWED`); the package's own modules and the standard library are
  imported at module level.
- The pure models import nothing of the film, the structures or the orchestrators,
  and no layer imports one above it in the pipeline (:data:`LAYERS`).
- The command line loads no optional heavy dependency.
- Every subpackage and public module is in a package table and reachable as
  ``ehdfem.<name>`` (top level) or ``ehdfem.<package>.<name>``.
- No function body is longer than :data:`MAX_BODY_LINES` lines.
"""

from __future__ import annotations

import ast
import importlib
import subprocess
import sys
from pathlib import Path

import pytest

import ehdfem

PACKAGE = Path(ehdfem.__file__).parent

#: Third-party libraries that may be imported inside functions, with the reason.
LAZY_ALLOWED = {
    "matplotlib": "optional (the 'plot' extra); only the functions that draw need it",
    "dask": "optional (the 'sweep' extra)",
    "distributed": "optional (the 'sweep' extra)",
    "gmsh": "optional (the 'mesh' extra)",
    "h5py": "optional: the XDMF writer's HDF5 mode",
    "pyamg": "0.3 s to import, needed only for films above the AMG threshold",
    "meshio": "needed only by the VTU/XDMF writers",
}

#: Pure model modules: functions and frozen dataclasses on arrays.
PURE_MODELS = ("geometry", "lubricant", "contact", "friction", "wear", "nondim", "crank",
               "_validation")

#: What the pure models may import from the package.
PURE_MAY_IMPORT = ("ehdfem._validation", "ehdfem.geometry")

#: Each layer and what it may not import: the dependencies point down the pipeline
#: (film -> structure -> ehd -> running_in -> cases -> cli).
LAYERS = {
    "ehdfem.linalg": ("ehdfem.film", "ehdfem.structure", "ehdfem.ehd", "ehdfem.running_in",
                      "ehdfem.cases", "ehdfem.cli"),
    "ehdfem.film": ("ehdfem.structure", "ehdfem.ehd", "ehdfem.running_in", "ehdfem.cases",
                    "ehdfem.cli"),
    "ehdfem.structure": ("ehdfem.ehd", "ehdfem.running_in", "ehdfem.cases", "ehdfem.cli"),
    "ehdfem.ehd": ("ehdfem.running_in", "ehdfem.cases", "ehdfem.cli"),
    "ehdfem.running_in": ("ehdfem.cases", "ehdfem.cli"),
    "ehdfem.cases": ("ehdfem.cli",),
}

#: A function does one phase and fits on a screen (about 60 lines; 120 is too long).
MAX_BODY_LINES = 120


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _resolve(module: str, is_package: bool, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")
    if not is_package:
        base = base[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(module: str) -> list[tuple[str, bool, int]]:
    """(imported module, inside a function, line) for every import of ``module``."""
    path = MODULES[module]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_package = path.name == "__init__.py"
    local = set()
    for fn in ast.walk(tree):
        if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
            local.update(id(n) for n in ast.walk(fn) if isinstance(n, (ast.Import, ast.ImportFrom)))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.extend((a.name, id(node) in local, node.lineno) for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, is_package, node)
            if target == "__future__":
                continue
            for a in node.names:
                sub = f"{target}.{a.name}"
                out.append((sub if sub in MODULES else target, id(node) in local, node.lineno))
    return out


def _graph() -> dict[str, set[str]]:
    return {m: {t for t, _, _ in _imports(m) if t in MODULES and t != m} for m in MODULES}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def visit(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_no_import_cycle():
    # the parent package "ehdfem" re-exports the public API, so every module
    # "imports" it implicitly; only the explicit module-to-module edges count
    graph = {m: {t for t in ts if t != "ehdfem"} for m, ts in _graph().items()}
    assert _cycles(graph) == []


def test_function_local_imports_only_for_optional_libraries():
    offenders = []
    for m in MODULES:
        for target, inside, line in _imports(m):
            if not inside:
                continue
            if target == "importlib" and m == "ehdfem":  # the lazy ehdfem.<name> access
                continue
            if target.split(".")[0] not in LAZY_ALLOWED:
                offenders.append(f"{m}:{line} imports {target} inside a function")
    assert offenders == []


def test_pure_models_import_no_orchestrator():
    offenders = []
    for name in PURE_MODELS:
        m = f"ehdfem.{name}"
        for target, _, line in _imports(m):
            if target.startswith("ehdfem") and target not in PURE_MAY_IMPORT:
                offenders.append(f"{m}:{line} imports {target}")
    assert offenders == []


@pytest.mark.parametrize("layer", sorted(LAYERS))
def test_no_layer_imports_upwards(layer):
    offenders = []
    for m in MODULES:
        if m != layer and not m.startswith(layer + "."):
            continue
        for target, _, line in _imports(m):
            if target.startswith(LAYERS[layer]):
                offenders.append(f"{m}:{line} imports {target}")
    assert offenders == []


def test_the_command_line_loads_no_optional_dependency():
    code = ("import sys, ehdfem.cli; print(sorted(m for m in ('matplotlib', 'dask', 'distributed', "
            "'gmsh') if m in sys.modules))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]"


def _package_table(module) -> set[str]:
    """The ``name`` entries of a module docstring's table (double-backticked names)."""
    names = set()
    for line in (module.__doc__ or "").splitlines():
        first = line.strip().split("  ")[0]
        for piece in first.split(","):
            piece = piece.strip()
            if piece.startswith("``") and piece.endswith("``"):
                names.add(piece.strip("`"))
    return names


def _public_children(package: str) -> set[str]:
    prefix = package + "."
    return {
        m[len(prefix):]
        for m in MODULES
        if m.startswith(prefix) and "." not in m[len(prefix):] and not m[len(prefix):].startswith("_")
    }


@pytest.mark.parametrize("package", sorted(m for m, p in MODULES.items() if p.name == "__init__.py"))
def test_every_public_module_is_in_its_package_table(package):
    pkg = importlib.import_module(package)
    children = _public_children(package) - {"__main__"}
    assert children <= _package_table(pkg), sorted(children - _package_table(pkg))


@pytest.mark.parametrize("name", ehdfem.SUBMODULES)
def test_top_level_names_are_reachable(name):
    mod = getattr(ehdfem, name)
    assert mod.__name__ == f"ehdfem.{name}"


def test_no_long_function():
    long = []
    for m, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            body = fn.body
            if isinstance(body[0], ast.Expr) and isinstance(getattr(body[0], "value", None), ast.Constant):
                body = body[1:] or body
            n = fn.end_lineno - body[0].lineno + 1
            if n > MAX_BODY_LINES:
                long.append(f"{m}.{fn.name}: {n} lines")
    assert long == []
