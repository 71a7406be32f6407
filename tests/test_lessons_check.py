"""``python -m lessons check``: the shipped lessons pass, and each kind of broken lesson is
reported with its file, line and what is wrong (lessons/check.py, lessons/__main__.py)."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from lessons import check_files, lesson_files, load_lesson, scene_at, solution_scene
from lessons.lesson import SEED_EQUATIONS

REPO = Path(__file__).resolve().parents[1]

FRONT = """\
---
title: Broken on purpose
goals:
  - find the bug
equations: [6]
---
## Step: one
Text.

```setup
q: [0.3, 0.1, 1.0]
plane: horizontal
```
"""


def run_cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "lessons", *args], check=False, cwd=REPO,
                          capture_output=True, text=True, timeout=120)


def write(tmp_path: Path, body: str, name: str = "42-broken.md") -> Path:
    p = tmp_path / name
    p.write_text(FRONT + textwrap.dedent(body), encoding="utf-8")
    return p


def test_the_shipped_lessons_pass_and_cover_every_seed_equation() -> None:
    result = run_cli("check")
    assert result.returncode == 0, result.stdout + result.stderr
    assert "0 problem(s)" in result.stdout
    assert "seed equations covered: 1-46 (all of 1-46)" in result.stdout
    n = len(lesson_files())
    assert n >= 10 and result.stdout.count("\nok    ") + result.stdout.startswith("ok") == n


def test_the_union_of_equations_is_1_to_46() -> None:
    report = check_files(lesson_files())
    assert report.ok, [str(p) for p in report.problems]
    assert report.equations() == set(SEED_EQUATIONS)


def test_every_lesson_has_tasks_with_hints() -> None:
    for path in lesson_files():
        lesson = load_lesson(path, check_math=False)
        tasks = [s.task for s in lesson.steps if s.task is not None]
        assert len(tasks) >= 3, lesson.name
        assert all(t.hints for t in tasks)
        assert "condition" in {t.kind for t in tasks}, lesson.name


def test_scene_merging() -> None:
    lesson = load_lesson(REPO / "lessons" / "03-inertia-matrix.md", check_math=False)
    s1 = scene_at(lesson, 0)
    assert s1.q == (0.0, 0.1, 0.0) and s1.params == {"g": 0.0} and s1.panels is not None
    s2 = scene_at(lesson, 1)  # step 2 changes q only; the plane is kept from step 1
    assert s2.q == (0.3, 0.1, 1.0) and s2.params == {"g": 0.0}
    sol = solution_scene(lesson, 1)
    assert sol.q == (0.3, 0.1, 0.0) and sol.params == {"g": 0.0}


def cli_problem(tmp_path: Path, body: str) -> str:
    path = write(tmp_path, body)
    result = run_cli("check", str(path))
    assert result.returncode == 1, result.stdout
    assert "ERROR" in result.stdout and "1 lesson file(s)" in result.stdout
    return result.stdout


def test_bad_front_matter(tmp_path: Path) -> None:
    p = tmp_path / "43-bad.md"
    p.write_text("---\ntitle: x\ngoals:\n  - g\n---\n## Step: s\ntext\n", encoding="utf-8")
    result = run_cli("check", str(p))
    assert result.returncode == 1
    assert f"ERROR {p}:5: front matter is missing equations:" in result.stdout


def test_unknown_quantity(tmp_path: Path) -> None:
    out = cli_problem(tmp_path, """
        ```task
        prompt: p
        check: abs(d12x) < 1e-3
        hint: h
        solution: {q: [0.3, 0.1, 0]}
        ```
        """)
    assert f"{tmp_path / '42-broken.md'}:17: check: column 5: unknown name 'd12x'" in out


def test_syntax_error_in_a_check(tmp_path: Path) -> None:
    out = cli_problem(tmp_path, """
        ```task
        prompt: p
        check: abs(d12) <
        hint: h
        solution: {q: [0.3, 0.1, 0]}
        ```
        """)
    assert "42-broken.md:17: check: column" in out and "syntax error" in out


def test_unsafe_expression(tmp_path: Path) -> None:
    out = cli_problem(tmp_path, """
        ```task
        prompt: p
        check: __import__('os').system('echo pwned') == 0
        hint: h
        solution: {q: [0.3, 0.1, 0]}
        ```
        """)
    assert "42-broken.md:17: check:" in out and "pwned" not in out.split("ERROR")[0]
    assert "only the functions abs, min, max" in out


def test_failing_solution(tmp_path: Path) -> None:
    out = cli_problem(tmp_path, """
        ```task
        prompt: Make d12 vanish.
        check: abs(d12) < 1e-3
        hint: h
        solution: {q: [0.3, 0.1, 0.5]}
        ```
        """)
    assert ("42-broken.md:19: step 1 (one): the solution does not pass its check "
            "'abs(d12) < 1e-3': d12 = -0.0958851") in out


def test_check_that_already_passes(tmp_path: Path) -> None:
    out = cli_problem(tmp_path, """
        ```task
        prompt: p
        check: d22 > 1
        hint: h
        solution: {q: [0.3, 0.1, 0]}
        ```
        """)
    assert "42-broken.md:15: step 1 (one): the check 'd22 > 1' already passes" in out


def test_wrong_numeric_solution(tmp_path: Path) -> None:
    out = cli_problem(tmp_path, """
        ```task
        prompt: d22?
        answer: d22
        tolerance: 1e-6
        hint: h
        solution: 2.4
        ```
        """)
    assert ("42-broken.md:20: step 1 (one): the solution 2.4 does not match the answer "
            "d22 = 2.5") in out


def test_choice_out_of_range_and_false_verify(tmp_path: Path) -> None:
    out = cli_problem(tmp_path, """
        ```task
        prompt: which?
        options: [a, b]
        verify: C22 != 0
        hint: h
        solution: 3
        ```
        """)
    assert "verify 'C22 != 0' is false at the step's state (C22 = 0)" in out
    assert "the solution is option 3, but there are 2 options" in out


def test_invalid_state(tmp_path: Path) -> None:
    out = cli_problem(tmp_path, """
        ## Step: two
        ```setup
        q: [0, 0.9, 0]
        ```
        Text.
        """)
    assert "42-broken.md:16: step 2 (two): its state is invalid: q2 = 0.9 m is outside the stroke" \
        in out


def test_simulation_check_without_a_simulation(tmp_path: Path) -> None:
    out = cli_problem(tmp_path, """
        ```task
        prompt: p
        check: t > 1
        hint: h
        solution: {q: [0.3, 0.1, 0]}
        ```
        """)
    assert "the check reads t but neither the step nor its solution starts a simulation" in out


def test_answers_may_not_read_simulation_values(tmp_path: Path) -> None:
    out = cli_problem(tmp_path, """
        ```task
        prompt: p
        answer: work
        hint: h
        solution: 0
        ```
        """)
    assert "reads simulation values; answers are judged at the step's state" in out


def test_several_files_and_a_summary(tmp_path: Path) -> None:
    good = REPO / "lessons" / "03-inertia-matrix.md"
    bad = write(tmp_path, """
        ```task
        prompt: p
        check: nonsense(
        hint: h
        solution: {q: [0, 0, 0]}
        ```
        """)
    result = run_cli("check", str(good), str(bad))
    assert result.returncode == 1
    assert f"ok    {good}" in result.stdout.replace(str(REPO) + "/", str(REPO) + "/")
    assert "2 lesson file(s), 1 problem(s)" in result.stdout
    assert "not covered:" in result.stdout


def test_missing_file_and_usage() -> None:
    result = run_cli("check", "/nonexistent/99-none.md")
    assert result.returncode == 1 and "cannot read the file" in result.stdout
    assert run_cli().returncode == 2  # argparse: a command is required


def test_names_lists_the_quantities() -> None:
    result = run_cli("names")
    assert result.returncode == 0
    for word in ("d12", "c112", "C21", "f2y", "u3", "drift", "eig1"):
        assert word in result.stdout



@pytest.mark.parametrize("name", ["11-free-simulation.md", "12-control.md"])
def test_simulated_solutions_run(name: str) -> None:
    # the checker runs these solutions through the simulation engine
    report = check_files([REPO / "lessons" / name])
    assert report.ok, [str(p) for p in report.problems]
