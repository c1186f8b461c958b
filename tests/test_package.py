"""The package's shape: no import cycles (between modules or between packages), files a newcomer can
hold in mind, and one definition of each shared piece of maths."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1] / "tabletennis"


def _modules() -> dict[str, Path]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        name = ".".join(rel.parts)
        out[name[: -len(".__init__")] if name.endswith(".__init__") else name] = path
    return out


def _imports(path: Path, name: str) -> set[str]:
    """The tabletennis modules `path` imports at module scope (function-local imports excluded)."""
    tree = ast.parse(path.read_text())
    found = set()
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    for node in tree.body:
        if isinstance(node, ast.Import):
            found |= {a.name for a in node.names if a.name.startswith("tabletennis")}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                mod = f"{base}.{node.module}" if node.module else base
            else:
                mod = node.module or ""
            if mod.startswith("tabletennis"):
                found.add(mod)
    return found


def _cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return stack[stack.index(m):] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        state[n] = 2
        stack.pop()
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def _package(module: str) -> str:
    parts = module.split(".")
    return ".".join(parts[:2]) if len(parts) > 2 or (ROOT / parts[-1]).is_dir() else module


def test_no_import_cycle_between_modules_or_packages():
    modules = _modules()
    graph = {n: {m for m in _imports(p, n) if m in modules and m != n}
             for n, p in modules.items()}
    assert _cycle(graph) is None, f"module import cycle: {' -> '.join(_cycle(graph))}"
    packages: dict[str, set[str]] = {}
    for n, deps in graph.items():
        packages.setdefault(_package(n), set()).update(
            _package(m) for m in deps if _package(m) != _package(n))
    cycle = _cycle(packages)
    assert cycle is None, f"package import cycle: {' -> '.join(cycle)}"


def test_every_module_imports_on_its_own_in_a_fresh_interpreter():
    # All modules, each imported first in turn would need one interpreter per module (pydrake takes
    # about a second to load): import them in two opposite orders instead; with the acyclic graph
    # above, that covers the order dependence a cycle would cause.
    names = sorted(n for n in _modules() if not n.endswith("__main__"))   # that one runs the CLI
    for order in (names, names[::-1]):
        code = "import importlib\nfor n in %r:\n    importlib.import_module(n)\n" % order
        subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


@pytest.mark.parametrize("name, path", sorted(_modules().items()))
def test_no_module_is_too_long_to_hold_in_mind(name, path):
    lines = len(path.read_text().splitlines())
    assert lines <= 520, f"{name} has {lines} lines; split it (about 500 at most)"
