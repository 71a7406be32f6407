"""The shape of the code holds: layers, no import cycles, short functions, docs that stay inside.

Layers: ``rpr_core`` <- ``lessons`` <- ``app`` (ARCHITECTURE.md). Every import counts, including
those inside functions and under ``TYPE_CHECKING``: they are hidden, not absent. The figures
themselves come from ``tests/structure.py``.
"""

from __future__ import annotations

import re

import pytest
from structure import (
    LAYER,
    REPO,
    all_imports,
    cycles,
    function_lengths,
    import_graph,
    module_files,
)

# Third-party packages heavy enough to import only where needed (start-up time). latex2mathml
# serves only a new derivation (rpr_core/derivation.py): a cached one opens without it.
HEAVY = {"sympy", "scipy", "matplotlib", "latex2mathml"}
# The project's own imports that wait, and why: start-up time is the time to the first page
# (bench/bench_startup.py), so the server imports the tabs' code once viser serves the page, and
# each command of ``rpr-lab`` loads only its own code. They still count for cycles above.
DEFERRED = {
    ("app.server", "app.session"): "a tab's code, once the page is served",
    ("app.server", "app.scene"): "the initial camera, once the page is served",
    ("app.server", "rpr_core"): "the initial camera's arm, once the page is served; --arm",
    ("app.server", "lessons"): "only when --lesson names one to check",
    ("app.cli", "app.export.cli"): "only `rpr-lab export` needs it",
}
MAX_FUNCTION_LINES = 60


@pytest.fixture(scope="module")
def imports():
    return all_imports()


def test_the_analysis_sees_every_kind_of_import(tmp_path, monkeypatch):
    """The checks below can fail: a function-level and a TYPE_CHECKING import are both found."""
    import structure

    pkg = tmp_path / "rpr_core"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from app.b import X\n"
        "def f():\n    from rpr_core import b\n    import scipy.linalg\n")
    (pkg / "b.py").write_text("from . import a\n")
    monkeypatch.setattr(structure, "REPO", tmp_path)
    monkeypatch.setattr(structure, "PACKAGES", ("rpr_core",))
    found = {(i.target, i.in_function, i.type_checking) for i in structure.all_imports()}
    assert ("app", False, True) in found
    assert ("rpr_core.b", True, False) in found
    assert ("scipy", True, False) in found
    assert ("rpr_core.a", False, False) in found
    graph = structure.import_graph(structure.all_imports())
    assert structure.cycles(graph) == [["rpr_core.a", "rpr_core.b"]]


def test_layers_point_one_way(imports):
    """rpr_core imports neither lessons nor app; lessons does not import app."""
    wrong = [f"{i.importer} imports {i.target} (line {i.line})" for i in imports
             if i.target.split(".")[0] in LAYER
             and LAYER[i.target.split(".")[0]] > LAYER[i.importer.split(".")[0]]]
    assert not wrong, "\n".join(wrong)


def test_no_import_cycles(imports):
    assert cycles(import_graph(imports)) == []


def test_imports_inside_functions_are_only_of_heavy_libraries_or_for_start_up(imports):
    modules = module_files()
    inner = [f"{i.importer}:{i.line} imports {i.target}" for i in imports
             if i.in_function and (i.importer, i.target) not in DEFERRED
             and (i.target in modules or i.target.split(".")[0] not in HEAVY)]
    assert not inner, "\n".join(inner)
    used = {(i.importer, i.target) for i in imports if i.in_function}
    assert set(DEFERRED) <= used, f"no longer deferred: {set(DEFERRED) - used}"


def test_no_long_functions():
    long = [f"{name}: {n} lines" for n, name in function_lengths() if n > MAX_FUNCTION_LINES]
    assert not long, "\n".join(long)


def _code_files():
    for top in ("rpr_core", "lessons", "app", "tests", "bench"):
        yield from (REPO / top).rglob("*.py")


def test_code_names_no_tracker_numbers():
    pattern = re.compile(r"\b[Ii]ssues? #?\d+\b")
    hits = [f"{p.relative_to(REPO)}:{n}" for p in _code_files()
            for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
            if pattern.search(line)]
    assert not hits, "\n".join(hits)


def test_docs_point_only_into_the_repository():
    """No docstring or comment sends a reader to a file the repository does not have."""
    pattern = re.compile(r"(?<![\w/.])((?:shared|\.\./)[\w./-]*\.(?:md|txt))")
    hits = [f"{p.relative_to(REPO)}:{n}: {m.group(1)}" for p in _code_files()
            for n, line in enumerate(p.read_text(encoding="utf-8").splitlines(), 1)
            for m in pattern.finditer(line)]
    assert not hits, "\n".join(hits)
