"""Lessons on another arm than the seed's RPR: the front matter's ``arm:``, the names of
``lessons/arm_names.py`` (checked against the textbook's planar elbow, Spong et al. Sec. 7.4.2),
the checker and the Lessons panel switching the tab's arm."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_lessons_panel import _Session, _status, _Storage

from lessons import LessonError, parse_lesson
from lessons.arm_names import arm_formula_names, arm_live, arm_names, arm_parameters
from lessons.check import _random_dh_arms, check_files, judge_formula, scene_at
from lessons.expr import compile_expression
from rpr_core import Arm

ELBOW = Arm.preset("planar-rr")
LESSON = Path(__file__).resolve().parents[1] / "lessons" / "15-planar-elbow.md"
D11 = "m1*lc1**2 + m2*(a1**2 + lc2**2 + 2*a1*lc2*c2) + I1 + I2"
G1 = "(m1*lc1 + m2*a1)*g*c1 + m2*lc2*g*c12"


def _lesson(arm: str | None, task: str, setup: str = "q: [0.3, 0.5]") -> str:
    head = "---\ntitle: T\ngoals:\n  - g\n" + (f"arm: {arm}\n" if arm is not None else
                                               "equations: [5]\n") + "---\n"
    task_lines = "\n".join(line.strip() for line in task.splitlines())
    return (head + "## Step: s\n\nText.\n\n```setup\n" + setup + "\n```\n\n```task\n"
            "prompt: P\n" + task_lines + "\nhint: h\n```\n")


FORMULA = "formula: d11\nhide: [d11]\n        solution: " + D11


def test_front_matter_names_the_arm_default_rpr() -> None:
    lesson = parse_lesson(_lesson("planar-rr", FORMULA))
    assert lesson.arm == "planar-rr"
    assert parse_lesson(_lesson(None, "answer: d22\n        solution: 2.5",
                                "q: [0, 0.1, 0]")).arm == "rpr"
    assert scene_at(lesson, 0).q == (0.3, 0.5) and not scene_at(lesson, 0).seed_arm


@pytest.mark.parametrize("name", ["planar-xx", "<b>x</b>\u202e", "rp r"])
def test_an_unknown_arm_is_refused_naming_the_field(name: str) -> None:
    with pytest.raises(LessonError) as e:
        parse_lesson(_lesson(name, FORMULA))
    msg = str(e.value)
    assert "arm: unknown arm" in msg and "planar-rr" in msg
    assert repr(name.strip()) in msg  # quoted (escaped), never raw


@pytest.mark.parametrize(("task", "name"), [
    ("answer: a1t\n        solution: 1", "a1t"),
    ("answer: m3\n        solution: 1", "m3"),
    ("check: abs(f1x) < 1\n        solution: {q: [0, 0]}", "f1x"),
    ("formula: d33\n        solution: m2", "d33"),
])
def test_a_seed_only_name_is_refused_on_the_elbow(task: str, name: str) -> None:
    with pytest.raises(LessonError) as e:
        parse_lesson(_lesson("planar-rr", task))
    msg = str(e.value)
    assert repr(name) in msg and ("seed's RPR only" in msg or "unknown quantity" in msg)


def test_set_ups_of_the_elbow_take_two_joints_and_no_rpr_keys() -> None:
    with pytest.raises(LessonError, match="q: must be a list of 2 numbers"):
        parse_lesson(_lesson("planar-rr", FORMULA, "q: [0.3, 0.1, 0]"))
    with pytest.raises(LessonError, match="params: applies to the seed's RPR only"):
        parse_lesson(_lesson("planar-rr", FORMULA, "params: {m3: 2}"))


def test_elbow_parameters_from_its_description() -> None:
    p = arm_parameters(ELBOW)
    for i, (joint, link) in enumerate(zip(ELBOW.joints, ELBOW.links, strict=True), start=1):
        assert p[f"m{i}"] == link.mass and p[f"a{i}"] == joint.a
        assert p[f"lc{i}"] == pytest.approx(joint.a + link.com[0])
        assert p[f"I{i}"] == link.inertia[2][2]
    assert p["g"] == pytest.approx(9.81)
    assert "a1t" not in arm_names(ELBOW) and "m3" not in arm_names(ELBOW)


@pytest.mark.parametrize("seed", range(5))
def test_the_textbook_formulas_equal_the_arm_at_random_states(seed: int) -> None:
    """Spong eqs. (7.87)-(7.90) typed in the lesson language, against Arm's own numbers, at
    random variants of the elbow (masses, lengths, COMs, inertias, gravity) and states."""
    rng = np.random.default_rng(seed)
    names = arm_formula_names(ELBOW)
    d11, g1 = compile_expression(D11, names), compile_expression(G1, names)
    d12 = compile_expression("m2*(lc2**2 + a1*lc2*cos(q2)) + I2", names)
    for arm, _, qd, qdd in _random_dh_arms(ELBOW, 4):
        q = rng.uniform(-math.pi, math.pi, 2)
        live = arm_live(arm, q, qd, qdd)
        D, g = arm.inertia_matrix(q), arm.gravity_vector(q)
        assert d11.evaluate(live) == pytest.approx(D[0, 0], rel=1e-12)
        assert d12.evaluate(live) == pytest.approx(D[0, 1], rel=1e-12)
        assert g1.evaluate(live) == pytest.approx(g[0], rel=1e-12, abs=1e-12)
        assert live["tau1"] == pytest.approx(arm.inverse_dynamics(q, qd, qdd)[0], abs=1e-12)


def test_judge_formula_on_the_elbow_refuses_wrong_and_baked_formulas() -> None:
    lesson = parse_lesson(_lesson("planar-rr", FORMULA))
    task, scene = lesson.steps[0].task, scene_at(lesson, 0)
    assert task is not None
    assert judge_formula(task, scene, D11).ok
    assert not judge_formula(task, scene, D11.replace(" + I2", "")).ok
    value = arm_live(ELBOW, scene.q, scene.qd, scene.qdd)["d11"]
    assert not judge_formula(task, scene, f"{value!r}").ok  # right here, not everywhere
    bad = judge_formula(task, scene, "m3*lc3")
    assert not bad.ok and "unknown symbol" in bad.message


def test_the_checker_passes_the_elbow_lesson_and_catches_a_wrong_solution(
        tmp_path: Path) -> None:
    report = check_files([LESSON], strict=True)
    assert report.ok and not report.warnings, report.problems
    assert report.lessons[0].arm == "planar-rr"
    wrong = tmp_path / "15-planar-elbow.md"
    wrong.write_text(LESSON.read_text().replace("solution: m2*lc2**2 + I2",
                                                "solution: m2*lc2**2"))
    assert not check_files([wrong]).ok


class _ArmSession(_Session):
    def set_arm(self, arm: Arm, *, keep_state: bool = False) -> None:
        self.state = self.state.replace(arm=arm)
        self.changed()


def test_the_panel_switches_the_arm_and_back() -> None:
    from app.panels.lessons import LessonsPanel, shipped_lessons

    session = _ArmSession(_Storage())
    lessons = shipped_lessons()
    panel: Any = LessonsPanel(session, lessons)  # type: ignore[arg-type]
    elbow = next(x for x in lessons if x.arm == "planar-rr")
    panel.open(elbow)
    assert session.state.arm == ELBOW and tuple(session.state.q) == (0.4, 0.9)
    session.client.gui.by_label["Your answer"].fire("m2*lc2**2 + I2")
    assert _status(panel) == "pass"
    panel.open(next(x for x in lessons if x.name.startswith("03-")))
    assert session.state.arm.rpr is not None and len(session.state.q) == 3
    panel.open(elbow)
    panel.close_lesson()
    assert session.state.arm.rpr is not None


def test_the_hiding_style_is_on_before_the_lessons_arm_draws() -> None:
    """Lesson 15 hides the formula of d22 until it is answered. Its arm's panels may draw at
    once (a cached derivation): the hiding style is on before the panel switches the arm."""
    from app.panels.lessons import LessonsPanel, shipped_lessons

    seen: list[str] = []

    class _Watching(_ArmSession):
        def set_arm(self, arm: Arm, *, keep_state: bool = False) -> None:
            seen.append(panel.hide_html.content)
            super().set_arm(arm, keep_state=keep_state)

    session = _Watching(_Storage())
    lessons = shipped_lessons()
    panel: Any = LessonsPanel(session, lessons)  # type: ignore[arg-type]
    elbow = next(x for x in lessons if x.arm == "planar-rr")
    task = next(s.task for s in elbow.steps if s.task is not None and s.task.hide)
    panel.open(elbow, next(k for k, s in enumerate(elbow.steps) if s.task is task))
    assert seen, "the arm was not switched"
    assert all(f'data-lesson-hide="{" ".join(sorted(task.hide))}"' in c for c in seen), seen
