"""The shape of the code, read from its source with ``ast``: imports, cycles, function lengths.

``tests/test_architecture.py`` asserts on it; run it to print the figures ARCHITECTURE.md and the
closing notes quote::

    python3 tests/structure.py

The project's modules are every ``.py`` file under ``rpr_core/``, ``lessons/`` and ``app/``. An
import of ``a.b.c`` from a module outside package ``a.b`` also runs ``a/__init__.py`` and
``a/b/__init__.py``, so it counts as an import of those too; that is how a package ``__init__``
joins a cycle.
"""

from __future__ import annotations

import ast
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGES = ("rpr_core", "lessons", "app")
LAYER = {"rpr_core": 0, "lessons": 1, "app": 2}  # a module may import only its layer or lower
GENERATED = {"rpr_core._generated"}


@dataclass(frozen=True)
class Import:
    importer: str  # dotted module name
    target: str  # dotted module name it imports (a project module, or the top of a third party)
    line: int
    in_function: bool
    type_checking: bool


def module_files() -> dict[str, Path]:
    """Dotted name -> path of each project module."""
    out: dict[str, Path] = {}
    for pkg in PACKAGES:
        for path in sorted((REPO / pkg).rglob("*.py")):
            parts = list(path.relative_to(REPO).with_suffix("").parts)
            if parts[-1] == "__init__":
                parts.pop()
            out[".".join(parts)] = path
    return out


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _resolve(name: str, modules: dict[str, Path]) -> str:
    """The longest project module that ``name`` (a module or a name in one) refers to."""
    parts = name.split(".")
    while parts and ".".join(parts) not in modules:
        parts.pop()
    return ".".join(parts) if parts else name.split(".", maxsplit=1)[0]


def imports_of(module: str, modules: dict[str, Path]) -> list[Import]:
    path = modules[module]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    found: list[Import] = []

    def visit(node: ast.AST, in_function: bool, type_checking: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                visit(child, True, type_checking)
            elif isinstance(child, ast.If) and _is_type_checking(child.test):
                for stmt in child.body:
                    visit_stmt(stmt, in_function, True)
                for stmt in child.orelse:
                    visit_stmt(stmt, in_function, type_checking)
            else:
                visit_stmt(child, in_function, type_checking)

    def visit_stmt(stmt: ast.AST, in_function: bool, type_checking: bool) -> None:
        names: list[str] = []
        if isinstance(stmt, ast.Import):
            names = [a.name for a in stmt.names]
        elif isinstance(stmt, ast.ImportFrom):
            if stmt.level:
                base = package.split(".")
                base = base[: len(base) - (stmt.level - 1)]
                stem = ".".join(base + ([stmt.module] if stmt.module else []))
            else:
                stem = stmt.module or ""
            names = [f"{stem}.{a.name}" for a in stmt.names]
        for name in names:
            found.append(Import(module, _resolve(name, modules), stmt.lineno, in_function,
                                type_checking))
        if not isinstance(stmt, (ast.Import, ast.ImportFrom)):
            if isinstance(stmt, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda)):
                visit(stmt, True, type_checking)
            else:
                visit(stmt, in_function, type_checking)

    visit(tree, False, False)
    return found


def all_imports() -> list[Import]:
    modules = module_files()
    return [imp for m in modules for imp in imports_of(m, modules)]


def import_graph(imports: list[Import]) -> dict[str, set[str]]:
    """Module -> the project modules importing it runs (package ``__init__`` files included)."""
    modules = module_files()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for imp in imports:
        if imp.target not in modules:
            continue
        parts = imp.target.split(".")
        for k in range(1, len(parts) + 1):
            target = ".".join(parts[:k])
            own_ancestor = imp.importer == target or imp.importer.startswith(target + ".")
            if target in modules and target != imp.importer and not (
                    k < len(parts) and own_ancestor):
                graph[imp.importer].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan), each sorted."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def strongconnect(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strongconnect(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strongconnect(v)
    return sorted(out)


def function_lengths() -> list[tuple[int, str]]:
    """(lines, "module:qualified.name") of every function, longest first; generated code aside."""
    out: list[tuple[int, str]] = []
    for module, path in module_files().items():
        if module in GENERATED:
            continue

        def walk(node: ast.AST, prefix: str, module: str = module) -> None:
            for child in ast.iter_child_nodes(node):
                if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    name = f"{prefix}{child.name}"
                    out.append((child.end_lineno - child.lineno + 1,  # type: ignore[operator]
                                f"{module}:{name}"))
                    walk(child, name + ".")
                elif isinstance(child, ast.ClassDef):
                    walk(child, f"{prefix}{child.name}.")
                else:
                    walk(child, prefix)

        walk(ast.parse(path.read_text(encoding="utf-8")), "")
    return sorted(out, reverse=True)


def module_lines() -> dict[str, int]:
    return {m: len(p.read_text(encoding="utf-8").splitlines())
            for m, p in module_files().items()}


def report() -> str:
    imports = all_imports()
    modules = module_files()
    graph = import_graph(imports)
    comps = cycles(graph)
    inner = [i for i in imports if i.in_function]
    inner_own = [i for i in inner if i.target in modules]
    lengths = function_lengths()
    lines = module_lines()
    loc = sorted(lines.values())
    over = [f for f in lengths if f[0] > 60]
    rows = [
        f"modules: {len(modules)}, lines: {sum(loc)} "
        f"(median {loc[len(loc) // 2]}, largest {max(lines, key=lines.__getitem__)} {max(loc)})",
        f"import cycles (strongly connected groups): {len(comps)}",
        *[f"  {' <-> '.join(c)}" for c in comps],
        f"imports inside functions: {len(inner)} ({len(inner_own)} of the project's own modules)",
        f"largest function: {lengths[0][1]} ({lengths[0][0]} lines)",
        f"functions over 60 lines: {len(over)}",
        *[f"  {n:4d} {name}" for n, name in over],
        "lines per module (largest 10):",
        *[f"  {n:5d} {m}" for m, n in sorted(lines.items(), key=lambda kv: -kv[1])[:10]],
    ]
    return "\n".join(rows)


if __name__ == "__main__":
    print(report())
