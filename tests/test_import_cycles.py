"""No import circle among uri_core's modules: every import counts, at the top of a module, inside a function or
under TYPE_CHECKING, since each says that one module needs the other."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def module_name(package: Path, path: Path) -> str:
    parts = list(path.relative_to(package.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_graph(package: Path) -> dict[str, set[str]]:
    """Module -> the modules of `package` it imports (`from a import b` is a.b where a.b is a module)."""
    files = {module_name(package, p): p for p in package.rglob("*.py")}
    graph: dict[str, set[str]] = {}
    for name, path in files.items():
        level_base = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
        needed: set[str] = set()
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), filename=str(path))):
            if isinstance(node, ast.Import):
                needed.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:
                    parent = level_base[:len(level_base) - node.level + 1]
                    base = ".".join([*parent, base] if base else parent)
                needed.update(f"{base}.{a.name}" if f"{base}.{a.name}" in files else base for a in node.names)
        graph[name] = {m for m in needed if m in files and m != name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Every circle a depth-first walk meets, each as the modules along it, the first repeated at the end."""
    found: list[list[str]] = []
    on_path: list[str] = []
    done: set[str] = set()

    def walk(module: str) -> None:
        on_path.append(module)
        for needed in sorted(graph[module]):
            if needed in on_path:
                found.append([*on_path[on_path.index(needed):], needed])
            elif needed not in done:
                walk(needed)
        on_path.pop()
        done.add(module)

    for module in sorted(graph):
        if module not in done:
            walk(module)
    return found


def test_uri_core_has_no_import_cycle() -> None:
    graph = imports_graph(ROOT / "uri_core")
    assert "uri_core.sim.engine" in graph and graph["uri_core.sim.engine"], "the walk found no imports"
    assert cycles(graph) == [], "\n".join(" -> ".join(c) for c in cycles(graph))


def test_a_planted_cycle_is_found_whether_the_import_is_lazy_relative_or_for_types(tmp_path: Path) -> None:
    package = tmp_path / "pkg"
    (package / "sub").mkdir(parents=True)
    (package / "__init__.py").write_text("")
    (package / "sub" / "__init__.py").write_text("")
    (package / "a.py").write_text("from pkg.sub import b\n")
    (package / "sub" / "b.py").write_text("def f():\n    from .. import c\n")
    (package / "c.py").write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    import pkg.a\n")
    (package / "leaf.py").write_text("import os\nfrom pkg import a\n")
    assert cycles(imports_graph(package)) == [["pkg.a", "pkg.sub.b", "pkg.c", "pkg.a"]]
    (package / "c.py").write_text("import json\n")
    assert cycles(imports_graph(package)) == []
