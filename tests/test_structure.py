"""The extension's shape: no import cycles between its modules, and core/ never imports Blender.

Imports are read from the source with ``ast`` (every import statement, also those inside
functions: a lazy import hides a cycle from Python, not from a reader of the code).
"""
from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = "tetra_convexify"
EXTENSION = ("__init__.py", "cli.py", "core", "operators", "gpu_draw", "sample_scenes")
BLENDER_MODULES = {"bpy", "gpu", "gpu_extras", "bmesh", "mathutils", "bl_math"}


def extension_modules(root: Path = ROOT) -> dict[str, Path]:
    """Dotted module name -> file, for every .py file that ships in the extension."""
    out = {}
    for entry in EXTENSION:
        p = root / entry
        files = [p] if p.is_file() else sorted(p.rglob("*.py"))
        for f in files:
            parts = list(f.relative_to(root).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts = parts[:-1]
            out[".".join([PACKAGE, *parts])] = f
    return out


def _imported(module: str, path: Path, known: dict[str, Path]):
    """(target module, top-level name) for every import statement in ``path``."""
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            for a in node.names:
                yield a.name, a.name.split(".")[0]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            for a in node.names:  # "from . import storage" names a submodule
                sub = f"{target}.{a.name}"
                yield (sub if sub in known else target), target.split(".")[0]


def import_graph(known: dict[str, Path]) -> dict[str, set[str]]:
    return {m: {t for t, _ in _imported(m, p, known) if t in known and t != m} for m, p in known.items()}


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components with more than one module (Tarjan, iterative)."""
    index, low, on, stack, out = {}, {}, set(), [], []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on.add(root)
        while work:
            v, it = work[-1]
            w = next(it, None)
            if w is None:
                work.pop()
                if work:
                    low[work[-1][0]] = min(low[work[-1][0]], low[v])
                if low[v] == index[v]:
                    comp = []
                    while True:
                        x = stack.pop()
                        on.discard(x)
                        comp.append(x)
                        if x == v:
                            break
                    if len(comp) > 1:
                        out.append(sorted(comp))
            elif w not in index:
                index[w] = low[w] = len(index)
                stack.append(w)
                on.add(w)
                work.append((w, iter(sorted(graph.get(w, ())))))
            elif w in on:
                low[v] = min(low[v], index[w])
    return out


def test_cycle_finder_finds_a_planted_cycle():
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}, "e": set()}
    assert cycles(g) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycles_in_the_extension():
    known = extension_modules()
    assert f"{PACKAGE}.core.mesh.tetmesh" in known  # the walk sees the packages
    found = cycles(import_graph(known))
    assert not found, "modules that import each other (directly or through others): " + "; ".join(
        " <-> ".join(c) for c in found)


def test_core_packages_form_layers():
    """Package-level imports have no cycle either (modules can avoid cycles while their
    packages still depend on each other both ways)."""
    known = extension_modules()
    def pkg(m):
        parts = m.split(".")
        return ".".join(parts[:3]) if m.startswith(f"{PACKAGE}.core.") else ".".join(parts[:2])
    graph = {}
    for a, targets in import_graph(known).items():
        graph.setdefault(pkg(a), set()).update(pkg(b) for b in targets if pkg(b) != pkg(a))
    assert not cycles(graph), cycles(graph)


def test_core_never_imports_blender():
    known = extension_modules()
    bad = sorted(
        f"{p.relative_to(ROOT)} imports {top}"
        for m, p in known.items() if m.startswith(f"{PACKAGE}.core")
        for _, top in _imported(m, p, known) if top in BLENDER_MODULES
    )
    assert not bad, bad


def test_no_test_module_imports_another():
    """Shared test code lives in helpers.py, blender_harness.py or conftest.py."""
    bad = []
    for f in sorted((ROOT / "tests").rglob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            names = ([a.name for a in node.names] if isinstance(node, ast.Import)
                     else [node.module or ""] if isinstance(node, ast.ImportFrom) else [])
            bad += [f"{f.relative_to(ROOT)} imports {n}" for n in names if n.split(".")[-1].startswith("test_")]
    assert not bad, bad
