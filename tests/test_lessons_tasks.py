"""The task kinds and their checks: predict-then-see (hide), formula answers, varied
instances, shuffled choices with feedback, the checker's honesty findings and coverage
(lessons/lesson.py, lessons/check.py, lessons/expr.py)."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from lessons import parse_lesson
from lessons.check import (
    FORMULA_SAMPLES,
    coverage,
    evaluate_scene,
    honesty,
    judge_formula,
    option_order,
    scene_at,
    task_scene,
    visible_asked,
)
from lessons.expr import to_latex
from lessons.lesson import LessonError
from lessons.render import to_mathml

FRONT = """\
---
title: Tasks of every kind
goals:
  - predict first
equations: [6]
---
## Step: one
Text.

```setup
q: [0.3, 0.1, 1.0]
plane: horizontal
panels: [state, params, euler_lagrange]
```
"""


def lesson(task: str, front: str = FRONT):
    return parse_lesson(front + "\n```task\n" + textwrap.dedent(task).strip() + "\n```\n",
                        "<lesson>")


FORMULA = """\
prompt: Type $d_{12}$ as a formula.
formula: d12
hide: [d12]
hint: Eq. (6).
solution: -lc3*m3*sin(q3)
"""


def test_a_formula_task_parses_and_its_solution_is_checked() -> None:
    from lessons import check_lesson

    les = lesson(FORMULA)
    task = les.steps[0].task
    assert task is not None and task.kind == "formula" and task.hide == ("d12",)
    assert check_lesson(les) == []
    wrong = lesson(FORMULA.replace("-lc3*m3*sin(q3)", "lc3*m3*sin(q3)"))
    problems = check_lesson(wrong)
    assert len(problems) == 1 and "is not d12" in problems[0].message


def test_a_formula_solution_may_read_only_the_state_and_parameters() -> None:
    with pytest.raises(LessonError, match="unknown name 'd12'"):
        lesson(FORMULA.replace("-lc3*m3*sin(q3)", "d12"))


@pytest.mark.parametrize(("typed", "ok", "says"), [
    ("-lc3*m3*sin(q3)", True, f"all {FORMULA_SAMPLES}"),
    ("-m3 * lc3 * sin(q3)", True, "equal"),
    ("-lc3*m3*cos(q3)", False, "differs"),
    ("-0.25*sin(q3)", False, "differs"),  # right at the default arm only: many arms catch it
    ("-lc3*m3*sin(q3", False, "unbalanced parenthesis"),
    ("-lc3*m3*sin(theta3)", False, "unknown symbol 'theta3'"),
    ("d12", False, "unknown symbol 'd12'"),
    ("q3 < 1", False, "not a condition"),
    ("__import__('os')", False, "unknown function"),
    ("", False, "empty"),
])
def test_judging_a_typed_formula(typed: str, ok: bool, says: str) -> None:
    les = lesson(FORMULA)
    task = les.steps[0].task
    assert task is not None
    verdict = judge_formula(task, scene_at(les, 0), typed)
    assert verdict.ok is ok and says in verdict.message, verdict
    assert "Traceback" not in verdict.message


def test_typed_formulas_show_back_as_mathml() -> None:
    latex = to_latex("-lc3*m3*sin(q3) + qd1**2*(l1 + q2)/2")
    assert latex == (r"-l_{c3} \cdot m_{3} \cdot \sin\left(q_{3}\right) + "
                     r"\frac{{\dot{q}_{1}}^{2} \cdot \left(l_{1} + q_{2}\right)}{2}")
    out = to_mathml(latex, display=False)
    assert out.startswith("<math") and "<mi>sin</mi>" in out.replace(" ", "") or "sin" in out


NUMBER = """\
prompt: What is $d_{13}$, in kg·m²?
answer: d13
vary: [q, params]
hide: [d13]
tolerance: 1e-6
hint: Eq. (7).
solution: 0.05
"""


def test_varied_instances_are_deterministic_per_seed_and_differ_between_seeds() -> None:
    from lessons import check_lesson

    les = lesson(NUMBER.replace("0.05", str(evaluate_scene(scene_at(
        lesson(NUMBER.replace("0.05", "1")), 0))["d13"])))
    assert check_lesson(les) == []
    a, b, a2 = task_scene(les, 0, 1), task_scene(les, 0, 2), task_scene(les, 0, 1)
    assert a == a2 and a != b
    assert task_scene(les, 0, None) == scene_at(les, 0)
    values = {round(evaluate_scene(task_scene(les, 0, s))["d13"], 9) for s in range(8)}
    assert len(values) == 8  # two students' answers differ
    for s in range(8):  # drawn instances are valid arms with q2 in the stroke
        sc = task_scene(les, 0, s)
        arm = sc.arm()
        assert arm.q2_min <= sc.q[1] <= arm.q2_max
        assert sc.params["g"] == 0.0  # the step's plane is kept


def test_vary_applies_to_answers_only() -> None:
    with pytest.raises(LessonError, match="vary: applies to answer"):
        lesson(FORMULA + "vary: [q]\n")
    with pytest.raises(LessonError, match="vary must be a list"):
        lesson(NUMBER.replace("vary: [q, params]", "vary: [x]"))


def test_hide_names_known_quantities() -> None:
    with pytest.raises(LessonError, match="did you mean d12"):
        lesson(FORMULA.replace("hide: [d12]", "hide: [d1_2]"))


CHOICE = """\
prompt: Which entry of D is constant?
options:
  - $d_{11}$
  - $d_{22}$
  - $d_{13}$
  - $d_{12}$
feedback:
  - It grows with $q_2$, eq. (5).
  - Right: $m_2 + m_3$.
  - It has $\\cos q_3$ in it.
  - It has $\\sin q_3$ in it.
hint: Look at eq. (8).
solution: 2
"""


def test_choices_have_feedback_and_a_deterministic_shuffled_order() -> None:
    task = lesson(CHOICE).steps[0].task
    assert task is not None and len(task.feedback) == 4 and task.shuffle
    orders = {tuple(option_order(task, s)) for s in range(20)}
    assert all(sorted(o) == [0, 1, 2, 3] for o in orders) and len(orders) > 4
    assert option_order(task, 5) == option_order(task, 5)
    assert option_order(task, None) == [0, 1, 2, 3]
    still = lesson(CHOICE + "shuffle: false\n").steps[0].task
    assert still is not None and option_order(still, 5) == [0, 1, 2, 3]
    # where the right option lands is spread over the positions
    assert {option_order(task, s).index(1) for s in range(40)} == {0, 1, 2, 3}


def test_feedback_needs_one_text_per_option() -> None:
    with pytest.raises(LessonError, match="one text per option"):
        lesson(CHOICE.replace("  - It has $\\sin q_3$ in it.\n", ""))


def test_the_checker_counts_asked_quantities_on_screen() -> None:
    shown = lesson(FORMULA.replace("hide: [d12]\n", ""))
    assert [(k, n) for k, n, _ in visible_asked(shown)] == [(0, "d12")]
    assert "add hide: [d12]" in honesty(shown)[0].message
    assert visible_asked(lesson(FORMULA)) == []


def test_the_checker_finds_hidden_panels_named_and_solutions_they_need() -> None:
    task = """\
    prompt: Make $d_{12}$ vanish.
    check: abs(d12) < 1e-3
    hint: Use the Simulation panel.
    solution: {q: [0.3, 0.1, 0]}
    """
    les = lesson(task, FRONT.replace("panels: [state, params, euler_lagrange]",
                                     "panels: [euler_lagrange]"))
    msgs = [p.message for p in honesty(les)]
    assert any("names the Simulation panel" in m for m in msgs)
    assert any("sets q, which only the State panel can set" in m for m in msgs)
    ok = lesson(task.replace("Simulation panel", "slider of $q_3$"))
    assert honesty(ok) == []


def test_coverage_comes_from_what_tasks_read() -> None:
    cov = coverage([lesson(FORMULA)])
    assert cov[6][0] == "exercised" and cov[6][1] == ["00.1"]
    assert cov[5][0] == "shown"  # d11 is on the Euler-Lagrange panel, no task reads it
    assert cov[1][0] == "missing"  # J_ω is on no panel and no task reads it


def test_the_cli_prints_the_coverage_table_and_the_visible_count() -> None:
    import subprocess
    import sys

    repo = Path(__file__).resolve().parents[1]
    out = subprocess.run([sys.executable, "-m", "lessons", "check"], cwd=repo, check=False,
                         capture_output=True, text=True, timeout=300).stdout
    assert "coverage by what the tasks read:" in out
    rows = [line[5:].split()[0] for line in out.splitlines() if line.startswith("(")]
    assert len(rows) == 46 and set(rows) <= {"exercised", "shown", "missing"}
    assert "asked-for quantities visible before an answer is committed: " in out


def test_the_readme_examples_pass_the_strict_checker(tmp_path: Path) -> None:
    """Every complete lesson in lessons/README.md passes ``check --strict``, and together they
    show each new task kind and key."""
    import re

    from lessons.check import check_files

    readme = (Path(__file__).resolve().parents[1] / "lessons" / "README.md").read_text()
    blocks = re.findall(r"````markdown\n(.*?)\n````", readme, re.S)
    paths = []
    for i, text in enumerate(blocks):
        p = tmp_path / f"{i + 1:02d}-example.md"
        p.write_text(text + "\n", encoding="utf-8")
        paths.append(p)
    report = check_files(paths, strict=True)
    assert report.ok, [str(p) for p in report.problems]
    assert report.visible == 0 and len(report.lessons) == len(blocks) >= 4
    kinds = {s.task.kind for les in report.lessons for s in les.steps if s.task is not None}
    assert kinds == {"condition", "number", "formula", "choice"}
    joined = "\n".join(blocks)
    for key in ("hide:", "vary:", "feedback:", "formula:"):
        assert key in joined


def test_a_quantity_a_panel_cannot_hide_counts_as_visible() -> None:
    task = """\
    prompt: What is $\\tau_2$ now?
    answer: tau2
    hide: [tau2]
    hint: Eq. (25).
    solution: 0
    tolerance: 1e-9
    """
    front = FRONT.replace("panels: [state, params, euler_lagrange]",
                          "panels: [state, params, euler_lagrange, newton_euler]")
    assert [n for _, n, _ in visible_asked(lesson(task, front))] == ["tau2"]
    assert visible_asked(lesson(task)) == []  # the Euler-Lagrange panel can hide it


def test_the_shipped_lessons_are_honest_strict() -> None:
    """CI runs the checker strictly over every shipped lesson: no hidden panel named, every
    solution doable from the panels shown, no asked-for quantity on screen before the answer,
    and every equation (1)-(46) read by some task."""
    import subprocess
    import sys

    repo = Path(__file__).resolve().parents[1]
    result = subprocess.run([sys.executable, "-m", "lessons", "check", "--strict", "--no-table"],
                            cwd=repo, check=False, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "asked-for quantities visible before an answer is committed: 0" in result.stdout
    assert "exercised by tasks: 46, only shown: 0, missing: 0" in result.stdout
