"""The import rules that the import-linter contracts (pyproject.toml) cannot state.

- no import cycle at all among the project's modules, imports inside functions
  included (grimp, import-linter's graph, sees those);
- no private name crosses a module: ``from m import _x`` of a project module
  (ruff's PLC2701 lets a package import its own privates; SLF001 covers ``m._x``);
- inside ``sim/`` an import within a function is only for a heavy optional
  dependency (matplotlib, meshcat, ...), never for a module of the project.
"""

from __future__ import annotations

import ast
from pathlib import Path

import grimp

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("uam_pin", "controllers", "sim")

#: Third-party modules that sim/ may import inside a function: expensive to import
#: and needed only on some paths (plots, replay, live view, sweeps on Dask, the
#: home-pose optimizer, progress bars).
LAZY_OK = ("matplotlib", "meshcat", "pinocchio.visualize", "tornado", "zmq", "umsgpack",
           "tqdm", "distributed", "dask", "selenium", "scipy.optimize")

#: Imports inside a function by design: (file, module). The ``uam`` entry point imports
#: the command line inside ``main`` so that a Ctrl-C during those imports is one line;
#: ``uam reproduce`` imports its experiment tables (~0.15 s) only when it runs, so that
#: the other commands do not pay for them at start.
LAZY_BY_DESIGN = {("sim/cli/__init__.py", "sim.cli.uam"), ("sim/__init__.py", "sim.app"),
                  ("sim/cli/reproduce.py", "sim.studies.reproduce")}

#: Known exceptions in files this change could not edit (uam_pin/model.py imports the
#: vector check of uam_pin/frames.py); each is a (module, name) to remove when fixed.
PRIVATE_IMPORTS_TO_FIX = {("uam_pin.frames", "_as_vector")}


def _modules():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            yield path, ast.parse(path.read_text(), str(path))


def _strongly_connected(graph, modules: set[str]) -> list[set[str]]:
    """Tarjan's strongly connected components of the import graph with more than one module."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[set[str]] = []
    counter = [0]

    def visit(v: str) -> None:
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on_stack.add(v)
        for w in graph.find_modules_directly_imported_by(v) & modules:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = set()
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.add(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(component)

    for v in sorted(modules):
        if v not in index:
            visit(v)
    return out


def test_no_import_cycles():
    graph = grimp.build_graph(*PACKAGES, cache_dir=None)
    modules = {m for m in graph.modules if m.split(".")[0] in PACKAGES}
    assert len(modules) > 80
    cycles = _strongly_connected(graph, modules)
    assert cycles == [], f"import cycles: {cycles}"


def test_a_cycle_would_be_found():
    """The cycle check itself: two modules that import each other are one component."""

    class Graph:
        def find_modules_directly_imported_by(self, m):
            return {"a": {"b"}, "b": {"a", "c"}, "c": set()}[m]

    assert _strongly_connected(Graph(), {"a", "b", "c"}) == [{"a", "b"}]


def test_no_private_name_crosses_a_module():
    found = set()
    for path, tree in _modules():
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                if node.module.split(".")[0] not in PACKAGES:
                    continue
                for alias in node.names:
                    if alias.name.startswith("_") and not alias.name.startswith("__"):
                        found.add((node.module, alias.name, str(path.relative_to(ROOT))))
    unexpected = {f for f in found if f[:2] not in PRIVATE_IMPORTS_TO_FIX}
    assert unexpected == set(), f"private names imported across modules: {sorted(unexpected)}"


def test_sim_imports_inside_functions_only_heavy_optional_dependencies():
    bad = []
    for path, tree in _modules():
        if path.relative_to(ROOT).parts[0] != "sim":
            continue
        for fn in ast.walk(tree):
            if not isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                continue
            for node in ast.walk(fn):
                if isinstance(node, ast.Import):
                    names = [a.name for a in node.names]
                elif isinstance(node, ast.ImportFrom):
                    names = [node.module or ""]
                else:
                    continue
                for name in names:
                    if (str(path.relative_to(ROOT)), name) in LAZY_BY_DESIGN:
                        continue
                    if not any(name == ok or name.startswith(ok + ".") for ok in LAZY_OK):
                        bad.append(f"{path.relative_to(ROOT)}:{node.lineno}: {name}")
    assert bad == [], "move these imports to the top of their module:\n" + "\n".join(bad)
