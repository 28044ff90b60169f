"""Every arrow docs/architecture.md draws, checked on the source: which first-party package each package
imports (every import statement, including those inside functions), and that no package's modules, nor the
model library's subpackages, import each other in a circle (a circle kept alive by a local import is one)."""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: The project's packages, by import name, and their folders.
PACKAGES = {"orchestrator": ROOT / "orchestrator", "cosim": ROOT / "src" / "cosim", "balloon_app": ROOT / "balloon_app",
            "fmus": ROOT / "fmus", "examples": ROOT / "examples" / "spring_chain",
            "own_controller": ROOT / "examples" / "own_controller"}
#: The arrows of docs/architecture.md: what each package may import of the others.
ALLOWED = {
    "orchestrator": set(),  # the engine: no model, no application
    "cosim": set(),  # the model library: neither the engine nor the application
    "fmus": {"cosim", "orchestrator"},  # the FMU build: the model library, and the engine's reproducible archives
    "balloon_app": {"orchestrator", "cosim", "fmus"},
    "examples": {"orchestrator"},  # the engine's example (examples/spring_chain): no balloon
    "own_controller": {"cosim"},  # a user's controller FMU (examples/own_controller): the model library, no engine
}


def module_name(path: Path) -> tuple[str, bool]:
    """(dotted module name, whether it is a package's __init__) of a file under ROOT or ROOT/src."""
    relative = path.relative_to(ROOT / "src" if path.is_relative_to(ROOT / "src") else ROOT).with_suffix("")
    parts = list(relative.parts)
    if parts[-1] == "__init__":
        return ".".join(parts[:-1]), True
    return ".".join(parts), False


def imported_modules(path: Path) -> set[str]:
    """Every module ``path`` imports, relative imports resolved, anywhere in the file."""
    name, is_package = module_name(path)
    base = name.split(".") if is_package else name.split(".")[:-1]
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            prefix = base[:len(base) - node.level + 1] if node.level else []
            module = ".".join(prefix + ([node.module] if node.module else []))
            found.add(module)
            found.update(f"{module}.{alias.name}" for alias in node.names)
    return found


def sources(package: str) -> list[Path]:
    """The package's Python files."""
    return sorted(PACKAGES[package].rglob("*.py"))


def project_package(module: str) -> str | None:
    """The project package a module belongs to (fmus/native's scripts import generate and models: fmus)."""
    top = module.split(".")[0]
    return "fmus" if top in ("generate", "models") else top if top in PACKAGES else None


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_each_package_imports_only_what_the_architecture_allows(package):
    wrong = sorted(f"{path.relative_to(ROOT)} imports {module}" for path in sources(package)
                   for module in imported_modules(path)
                   if project_package(module) not in (None, package, *ALLOWED[package]))
    assert not wrong, "\n".join(wrong)


def module_graph(package: str, depth: int | None = None) -> dict[str, set[str]]:
    """Module -> the modules of the same package it imports; ``depth``: modules cut to their first ``depth``
    name parts (cosim.mpc.qp -> cosim.mpc for 2), so the graph is one of subpackages."""
    modules = {module_name(p)[0]: p for p in sources(package)}

    def cut(name: str) -> str:
        return name if depth is None else ".".join(name.split(".")[:depth])

    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        targets = {m if m in modules else m.rpartition(".")[0] for m in imported_modules(path)}
        graph.setdefault(cut(name), set()).update(cut(t) for t in targets if t in modules and cut(t) != cut(name))
    return graph


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan's algorithm, iteratively)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    found = []
    for root in graph:
        if root in index:
            continue
        work = [(root, iter(sorted(graph.get(root, ()))))]
        index[root] = low[root] = len(index)
        stack.append(root)
        while work:
            node, successors = work[-1]
            advanced = False
            for successor in successors:
                if successor not in index:
                    index[successor] = low[successor] = len(index)
                    stack.append(successor)
                    work.append((successor, iter(sorted(graph.get(successor, ())))))
                    advanced = True
                    break
                if successor in stack:
                    low[node] = min(low[node], index[successor])
            if advanced:
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def test_the_circle_finder_finds_a_circle():
    assert circles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert circles({"a": {"b"}, "b": set()}) == []


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_no_modules_of_a_package_import_each_other_in_a_circle(package):
    assert circles(module_graph(package)) == []


def test_the_model_librarys_subpackages_import_each_other_in_no_circle():
    """E.g. the MPC (cosim.mpc) and the control laws wrapping it (cosim.controllers), the UGV and its wheels."""
    assert circles(module_graph("cosim", depth=2)) == []


def test_the_fmu_scripts_import_only_what_the_fmus_carry():
    """fmus/NAME.py runs inside its FMU, which carries the model library and pythonfmu only (and Python's own)."""
    carried = {"cosim", "pythonfmu", *sys.stdlib_module_names}
    wrong = sorted(f"{path.name} imports {module}" for path in (ROOT / "fmus").glob("[A-Z]*.py")
                   for module in imported_modules(path) if module.split(".")[0] not in carried)
    assert not wrong, wrong
