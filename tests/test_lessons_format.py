"""Parsing lesson files (lessons/lesson.py, lessons/values.py, lessons/render.py): the format and
its error messages, each naming the file and line."""

from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from lessons import LessonError, find_lesson, lesson_files, load_all, parse_lesson
from lessons.render import MathError, math_fragments, to_html
from lessons.values import ValueSyntaxError, as_number, parse_block, parse_value

FRONT = """\
---
title: A test lesson
goals:
  - learn one thing
equations: [5, 7-9]
---
"""

STEP = """\
## Step: Make d12 vanish

Text with $d_{12}$.

```setup
q: [0.3, 0.1, 1.0]
plane: horizontal
```

```task
prompt: Make $d_{12}$ zero.
check: abs(d12) < 1e-3
hint: eq. (6)
hint: sin(q3) = 0
solution: {q: [0.3, 0.1, 0]}
explain: $q_3 = 0$.
```
"""


def parse(text: str) -> object:
    return parse_lesson(textwrap.dedent(text), "07-test.md")


def problems(text: str) -> list[str]:
    with pytest.raises(LessonError) as info:
        parse(text)
    return [str(p) for p in info.value.problems]


def test_a_well_formed_lesson() -> None:
    lesson = parse(FRONT + "Intro text.\n\n" + STEP)
    assert lesson.number == 7 and lesson.slug == "test" and lesson.name == "07-test"
    assert lesson.title == "A test lesson"
    assert lesson.goals == ("learn one thing",)
    assert lesson.equations == (5, 7, 8, 9)
    assert lesson.intro == "Intro text."
    (step,) = lesson.steps
    assert step.title == "Make d12 vanish" and step.line == 9 and step.setup.line == 13
    assert step.setup.q == (0.3, 0.1, 1.0) and step.setup.params == {"g": 0.0}
    task = step.task
    assert task.kind == "condition" and task.hints == ("eq. (6)", "sin(q3) = 0")
    assert task.check.names == {"d12"}
    assert task.solution.q == (0.3, 0.1, 0.0)
    assert task.line == 18 and task.solution_line == 23


def test_number_and_choice_tasks() -> None:
    lesson = parse(FRONT + textwrap.dedent("""\
        ## Step: a number
        ```task
        prompt: d22?
        answer: d22
        tolerance: 2%
        hint: m2 + m3
        solution: 2.5
        ```
        ## Step: a choice
        ```task
        prompt: which?
        options:
          - first
          - second
        verify: C22 == 0
        hint: think
        solution: 2
        ```
        ## Step: absolute tolerance
        ```task
        prompt: q?
        answer: q1
        tolerance: 1e-3
        hint: look
        solution: pi/2 - pi/2
        ```
        """))
    num, choice, absolute = (s.task for s in lesson.steps)
    assert num.kind == "number" and num.rel and num.tolerance == pytest.approx(0.02)
    assert num.accepts(2.54, 2.5) and not num.accepts(2.6, 2.5)
    assert choice.kind == "choice" and choice.options == ("first", "second")
    assert choice.solution == 2 and choice.verify.names == {"C22"}
    assert not absolute.rel and absolute.solution == 0.0


@pytest.mark.parametrize(("text", "line", "message"), [
    ("no front matter\n## Step: x\ntext", 1, "a lesson starts with front matter"),
    ("---\ntitle: t\n", 1, "front matter is not closed"),
    ("---\ntitle: t\ngoals:\n  - g\n---\n## Step: s\ntext\n", 5, "missing equations:"),
    ("---\ntitle: t\ngoals:\n  - g\nequations: [1]\ntitel: x\n---\n## Step: s\ntext\n", 6,
     "unknown key 'titel' in front matter (did you mean title?)"),
    ("---\ntitle: t\ngoals:\n  - g\nequations: [47]\n---\n## Step: s\ntext\n", 5,
     "the seed has no equation 47"),
    ("---\ntitle: t\ngoals:\n  - g\nequations: [9-3]\n---\n## Step: s\ntext\n", 5,
     "runs backwards"),
    ("---\ntitle: t\ngoals:\n  - g\nequations: [one]\n---\n## Step: s\ntext\n", 5,
     "is not an equation number"),
    ("---\ntitle: t\ngoals: []\nequations: [1]\n---\n## Step: s\ntext\n", 3,
     "goals must be a list"),
    ("---\ntitle t\n---\n", 2, "expected 'key: value'"),
    (FRONT + "just text\n", 7, "at least one '## Step: title'"),
    (FRONT + "# Heading\n## Step: s\ntext\n", 7, "headings '#'/'## ' are reserved"),
    (FRONT + "```setup\nq: [0, 0, 0]\n```\n## Step: s\ntext\n", 7, "before the first '## Step:'"),
    (FRONT + "## Step: s\n```task\nprompt: p\n", 8, "is not closed by ```"),
    (FRONT + "## Step: s\n```setup\nq: [0, 0, 0]\n```\n```setup\nq: [0, 0, 0]\n```\n", 11,
     "at most one ```setup block"),
    (FRONT + "## Step: s\n", 7, "has neither text nor a task"),
    (FRONT + "## Step: s\n$\\begin{bmatrix} a$\n", 8, "does not convert to MathML"),
])
def test_front_matter_and_structure_errors(text: str, line: int, message: str) -> None:
    found = problems(text)
    assert any(p.startswith(f"07-test.md:{line}: ") and message in p for p in found), found


def setup_problem(body: str) -> list[str]:
    return problems(FRONT + f"## Step: s\ntext\n```setup\n{body}\n```\n")


@pytest.mark.parametrize(("body", "message"), [
    ("q: [0, 0.1]", "q must be a list of 3 numbers"),
    ("qd: [0, zero, 0]", "qd: expected a number, got 'zero'"),
    ("q: [0, 1e999, 0]", "q: q must be finite"),
    ("qdd: 5", "qdd must be a list of 3 numbers"),
    ("params: {m9: 1}", "unknown parameter 'm9'; known: m1, m2"),
    ("params: {m1: heavy}", "params.m1: expected a number"),
    ("params: 3", "params must be a mapping"),
    ("plane: diagonal", "plane must be vertical or horizontal"),
    ("plane: vertical\nparams: {g: 0}", "contradicts params g"),
    ("view: {show_force: true}", "unknown view option 'show_force'"),
    ("view: {show_forces: yes}", "view option show_forces must be a bool"),
    ("panels: [state, spaceship]", "unknown panel 'spaceship'"),
    ("simulate: {source: warp}", "simulate: source must be one of"),
    ("simulate: {source: pd, q_ref: [0, 0, 0], Kp: [1, 1, -1], Kd: [1, 1, 1]}",
     "simulate: Kp must be >= 0"),
    ("camera: [0, 0, 1]", "unknown key 'camera' in ```setup"),
    ("q: [0, 0, 0]\nq: [0, 0, 0]", "q given twice"),
    ("q: [0, 0, 0", "expected ',' or ']'"),
])
def test_setup_errors(body: str, message: str) -> None:
    found = setup_problem(body)
    # the block's keys start on line 10
    assert any(p.startswith(("07-test.md:10: ", "07-test.md:11: ")) and message in p
               for p in found), found


def task_problem(body: str) -> list[str]:
    return problems(FRONT + f"## Step: s\ntext\n```task\n{body}\n```\n")


@pytest.mark.parametrize(("body", "message"), [
    ("prompt: p\nhint: h\nsolution: 1", "exactly one of check:"),
    ("prompt: p\ncheck: q1 > 0\nanswer: q1\nhint: h\nsolution: {q: [1, 0, 0]}",
     "found check, answer"),
    ("check: q1 > 0\nhint: h\nsolution: {q: [1, 0, 0]}", "needs prompt:"),
    ("prompt: p\ncheck: q1 > 0\nsolution: {q: [1, 0, 0]}", "at least one hint:"),
    ("prompt: p\ncheck: q1 > 0\nhint: h", "needs solution:"),
    ("prompt: p\ncheck: q1 + 1\nhint: h\nsolution: {q: [1, 0, 0]}", "must be a condition"),
    ("prompt: p\nanswer: q1 > 1\nhint: h\nsolution: 1", "must be a number"),
    ("prompt: p\ncheck: abs(d21x) < 1e-3\nhint: h\nsolution: {q: [1, 0, 0]}",
     "unknown name 'd21x'"),
    ("prompt: p\ncheck: abs(d12 < 1e-3\nhint: h\nsolution: {q: [1, 0, 0]}", "syntax error"),
    ("prompt: p\ncheck: __import__('os').system('rm -rf /') == 0\nhint: h\n"
     "solution: {q: [1, 0, 0]}", "only the functions"),
    ("prompt: p\ncheck: q1.__class__ == 0\nhint: h\nsolution: {q: [1, 0, 0]}",
     "Attribute is not allowed"),
    ("prompt: p\ncheck: q1 > 0\nhint: h\nsolution: 3", "is a set-up mapping"),
    ("prompt: p\ncheck: q1 > 0\nhint: h\nsolution: {qq: [1, 0, 0]}", "unknown key 'qq'"),
    ("prompt: p\ncheck: q1 > 0\nhint: h\nsolution: {q: [1, 0, 0], run: 99}",
     "run must be in (0, 30]"),
    ("prompt: p\nanswer: d22\ntolerance: -1\nhint: h\nsolution: 2.5", "tolerance must be > 0"),
    ("prompt: p\nanswer: d22\nhint: h\nsolution: lots", "solution: expected a number"),
    ("prompt: p\noptions:\n  - only one\nhint: h\nsolution: 1", "at least two text items"),
    ("prompt: p\noptions: [a, b]\nhint: h\nsolution: 1.5", "number of the right option"),
    ("prompt: p\ncheck: q1 > 0\nhint: h\nsolution: {q: [1, 0, 0]}\nmood: happy",
     "unknown key 'mood'"),
    ("prompt: $\\frac{1}{$\ncheck: q1 > 0\nhint: h\nsolution: {q: [1, 0, 0]}", "MathML"),
])
def test_task_errors(body: str, message: str) -> None:
    found = task_problem(body)
    assert any(message in p and p.startswith("07-test.md:") for p in found), found


def test_expression_errors_name_the_line_of_the_key() -> None:
    found = task_problem("prompt: p\nhint: h\ncheck: abs(d12 < 1e-3\nsolution: {q: [1, 0, 0]}")
    assert any(p.startswith("07-test.md:12: check: ") for p in found), found


def test_values_language() -> None:
    assert parse_value("[1, -2.5e-1, pi/2]") == [1.0, -0.25, "pi/2"]
    assert parse_value("{a: 'x, y', b: \"q\\\"\", c: [true, false, null]}") == {
        "a": "x, y", "b": 'q"', "c": [True, False, None]}
    assert parse_value("{source: pd, Kp: [max(1, 2), 3, 4],}") == {
        "source": "pd", "Kp": ["max(1, 2)", 3.0, 4.0]}
    assert as_number("-pi/4") == pytest.approx(-0.7853981633974483)
    with pytest.raises(ValueError, match="expected a number"):
        as_number("q1 + 1")  # no live names in constants
    with pytest.raises(ValueError):
        as_number(True)
    for bad in ("[1, 2", "{a 1}", "{a: 1, a: 2}", "[1] x", "'open"):
        with pytest.raises(ValueSyntaxError):
            parse_value(bad, 3)
    entries = parse_block(["text: first line", "  second line", "", "  after a gap",
                           "# a comment", "list:", "  - a", "  - b"], 10)
    assert [(e.key, e.line) for e in entries] == [("text", 10), ("list", 15)]
    assert entries[0].value == "first line\nsecond line\n\nafter a gap"
    assert entries[1].value == ["a", "b"]
    with pytest.raises(ValueSyntaxError) as info:
        parse_block(["  indented first"], 4)
    assert info.value.line == 4


def test_render_markdown_and_math() -> None:
    out = to_html("A **bold** *word*, `code`, \\$5 and $x^2$.\n\n- one\n- two $y$\n\n"
                  "1. first\n2. second\n\n### Sub\n\n$$D = \\begin{bmatrix} a \\\\ b"
                  " \\end{bmatrix}$$")
    assert "<strong>bold</strong>" in out and "<em>word</em>" in out and "<code>code</code>" in out
    assert "$5" in out and out.count("<math") == 3
    assert "<ul><li>one</li><li>two <math" in out and "<ol><li>first</li>" in out
    assert "<h5>Sub</h5>" in out and 'display="block"' in out
    assert math_fragments("a $x$ b $$y$$ \\$ c") == [("x", False), ("y", True)]


@pytest.mark.parametrize("text", [
    "<img src=x onerror=alert(1)>", "<script>alert(1)</script>", "**<b onclick=x>**",
])
def test_render_escapes_markup(text: str) -> None:
    out = to_html(text)
    assert "<img" not in out and "<script" not in out and "<b " not in out


@pytest.mark.parametrize("latex", [r"\text{<img src=x onerror=alert(1)>}",
                                   r"\href{javascript:alert(1)}{x}"])
def test_math_that_would_inject_markup_is_refused(latex: str) -> None:
    with pytest.raises(MathError):
        to_html(f"${latex}$")


def test_shipped_lessons_are_found_and_readme_is_not_a_lesson() -> None:
    files = lesson_files()
    assert len(files) >= 10
    assert all(f.name[:2].isdigit() for f in files)
    assert "README.md" not in {f.name for f in files}
    assert (Path(files[0]).parent / "README.md").exists()
    names = [x.name for x in load_all(check_math=False)]
    assert names == sorted(names) and len(set(names)) == len(names)


def test_find_lesson() -> None:
    pool = load_all(check_math=False)
    assert find_lesson("03-inertia-matrix", pool).number == 3
    assert find_lesson("inertia-matrix", pool).number == 3
    assert find_lesson("3", pool).number == 3
    assert find_lesson("03-inertia-matrix.md", pool).number == 3
    assert find_lesson("christoffel", pool).slug == "christoffel-symbols"
    with pytest.raises(ValueError, match="matches no lesson; lessons: 01-"):
        find_lesson("quantum", pool)
    with pytest.raises(ValueError, match="matches several lessons"):
        find_lesson("newton-euler", pool)


def test_a_key_with_no_value_is_an_empty_value_not_a_crash():
    """``hint:`` alone on its line (nothing below it either) parses to an empty value, which the
    lesson parser then reports like any other bad value."""
    entries = parse_block(["hint:", "kind: number"], 7)
    assert [(e.key, e.value, e.line) for e in entries] == [("hint", "", 7), ("kind", "number", 8)]
