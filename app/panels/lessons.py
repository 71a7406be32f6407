"""Lessons panel: pick a lesson, walk its steps, do its tasks with live feedback.

The lesson files, their checks and the live quantities live in the ``lessons`` package (no viser);
this module only shows them and applies their set-ups through the ``Session`` API. A condition
task is re-checked after every display update (``session.add_listener``); a numeric answer is
typed and checked on Enter or "Check answer"; a multiple choice is one button per option.

Predict, then see: a task with ``hide:`` keeps what it asks about off the screen (the panels'
numbers with those ``data-k`` keys, through one ``<style>`` element, and the 3D layers that label
them) until the student commits an answer; then it reveals, compares and explains. Numeric answers
are judged at the step's frozen state (``lessons.task_scene``: the set-up's, or an instance drawn
from the student's seed), never the live one. Formula answers are judged by
``lessons.check.judge_formula`` and shown back as MathML. The status line never shows the
quantities of an unmet check.

Progress (the open lesson, its step, the tasks done, attempts, hints and solutions used, the
student's seed) survives a page reload and can be downloaded as JSON or CSV: it is written to the
browser's localStorage through viser's ``client.local_storage`` and read back when the tab
connects again. (``add_html`` content is set with innerHTML, so a script in the page could not do
this; the round trip goes through the websocket instead.) ``rpr-lab --lesson NAME`` opens that
lesson in every new tab.
"""

from __future__ import annotations

import csv
import html
import io
import json
import random
import re
import sys
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING, Any

from viser import GuiApi

from app.format import parse_number
from app.tab import CLASSROOM, LESSONS
from lessons import (
    ExpressionError,
    Lesson,
    Task,
    find_lesson,
    load_all,
    scene_at,
    solution_scene,
    task_scene,
)
from lessons.arm_names import arm_live
from lessons.check import evaluate_scene, judge_formula, option_order
from lessons.expr import to_latex
from lessons.quantities import VIEW_SHOWS, SimValues, live_view
from lessons.render import MathError, to_html, to_mathml
from rpr_core import RPRParams
from rpr_core._excerpt import EXCERPT_CHARS, excerpt
from rpr_core.arm import seed_arm
from rpr_core.quantities import quantities_at

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["STORAGE_KEY", "LessonsPanel", "Progress", "build", "data_keys", "hide_style"]

STORAGE_KEY = "rpr-lab.lessons"
NICKNAME_CHARS = 40
NO_LESSON = "Choose a lesson…"
_UNREAD = object()  # saved progress not read (yet, or the browser did not answer)

_cache_lock = threading.Lock()
_lessons_cache: list[Lesson] | None = None
_html_cache: dict[tuple[str, str], str] = {}


def shipped_lessons() -> list[Lesson]:
    """The package's lessons, parsed once per process (math is rendered on demand)."""
    global _lessons_cache
    with _cache_lock:
        if _lessons_cache is None:
            _lessons_cache = load_all(check_math=False)
        return _lessons_cache


def render(key: str, text: str) -> str:
    """Lesson Markdown + LaTeX as HTML with MathML (cached); an error shows inline."""
    k = (key, text)
    with _cache_lock:
        if k in _html_cache:
            return _html_cache[k]
    try:
        out = to_html(text)
    except MathError as e:
        out = f'<div class="msg">{html.escape(str(e))}</div>'
    with _cache_lock:
        _html_cache[k] = out
    return out


def render_inline(key: str, text: str) -> str:
    """Like ``render`` for one line (a title, a goal, an option): no paragraph around it."""
    out = render(key, text)
    if out.startswith("<p>") and out.endswith("</p>") and out.count("<p>") == 1:
        return out[3:-4]
    return out


def _shown(answer: str) -> str:
    """A typed answer as the feedback quotes it: as typed, or an excerpt when it is long."""
    return answer if len(answer) <= EXCERPT_CHARS else excerpt(answer)


def _counts(raw: Any) -> dict[str, dict[int, int]]:
    return {str(k): {int(i): int(n) for i, n in dict(v).items()} for k, v in dict(raw).items()}


def _sets(raw: Any) -> dict[str, set[int]]:
    return {str(k): {int(i) for i in v} for k, v in dict(raw).items()}


@dataclass
class Progress:
    """Which lesson is open, at which step, which steps' tasks are done (per lesson), and how:
    attempts, hints and solutions used, answers committed; the student's instance seed."""

    current: str | None = None
    steps: dict[str, int] = field(default_factory=dict)
    done: dict[str, set[int]] = field(default_factory=dict)
    attempts: dict[str, dict[int, int]] = field(default_factory=dict)
    hints: dict[str, dict[int, int]] = field(default_factory=dict)
    solutions: dict[str, set[int]] = field(default_factory=dict)
    committed: dict[str, set[int]] = field(default_factory=dict)  # answers revealed
    instances: dict[str, dict[int, int]] = field(default_factory=dict)  # new instances asked
    seed: int | None = None
    nickname: str = ""  # shown to the lecturer only if the student typed one

    def count(self, table: dict[str, dict[int, int]], lesson: str, step: int) -> int:
        return table.get(lesson, {}).get(step, 0)

    def bump(self, table: dict[str, dict[int, int]], lesson: str, step: int,
             to: int | None = None) -> int:
        row = table.setdefault(lesson, {})
        row[step] = row.get(step, 0) + 1 if to is None else max(row.get(step, 0), to)
        return row[step]

    def to_json(self) -> str:
        def counts(t: dict[str, dict[int, int]]) -> dict[str, dict[str, int]]:
            return {k: {str(i): n for i, n in sorted(v.items())} for k, v in t.items()}

        return json.dumps({"v": 2, "current": self.current, "steps": self.steps,
                           "done": {k: sorted(v) for k, v in self.done.items()},
                           "attempts": counts(self.attempts), "hints": counts(self.hints),
                           "solutions": {k: sorted(v) for k, v in self.solutions.items()},
                           "committed": {k: sorted(v) for k, v in self.committed.items()},
                           "instances": counts(self.instances), "seed": self.seed,
                           "nickname": self.nickname}, sort_keys=True)

    @classmethod
    def from_json(cls, text: str | None) -> Progress:
        """Progress from stored JSON (version 1 or 2); anything malformed gives empty
        progress."""
        if not text:
            return cls()
        try:
            data = json.loads(text)
            current = data.get("current")
            steps = {str(k): int(v) for k, v in dict(data.get("steps", {})).items()}
            done = _sets(data.get("done", {}))
            attempts = _counts(data.get("attempts", {}))
            hints = _counts(data.get("hints", {}))
            solutions = _sets(data.get("solutions", {}))
            committed = _sets(data.get("committed", {}))
            instances = _counts(data.get("instances", {}))
            seed = data.get("seed")
            nickname = data.get("nickname", "")
            if not isinstance(nickname, str):
                raise ValueError("nickname")
            if current is not None and not isinstance(current, str):
                raise ValueError("current")
            if seed is not None and (not isinstance(seed, int) or not 0 <= seed < 2**31):
                raise ValueError("seed")
        except (ValueError, TypeError, AttributeError, OverflowError, RecursionError):
            return cls()  # OverflowError: int(1e400); RecursionError: [[[[...]]]]
        return cls(current=current, steps=steps, done=done, attempts=attempts, hints=hints,
                   solutions=solutions, committed=committed, instances=instances, seed=seed,
                   nickname=nickname.strip()[:NICKNAME_CHARS])

    def to_csv(self, lessons: list[Lesson]) -> str:
        """One row per step with a task of every lesson the student opened."""
        out = io.StringIO()
        w = csv.writer(out, lineterminator="\n")
        w.writerow(["lesson", "step", "title", "kind", "solved", "attempts", "hints",
                    "solution_used", "seed"])
        for lesson in lessons:
            if lesson.name not in self.steps:
                continue
            for i, step in enumerate(lesson.steps):
                if step.task is None:
                    continue
                w.writerow([lesson.name, i + 1, step.title, step.task.kind,
                            int(i in self.done.get(lesson.name, set())),
                            self.count(self.attempts, lesson.name, i),
                            self.count(self.hints, lesson.name, i),
                            int(i in self.solutions.get(lesson.name, set())),
                            "" if self.seed is None else self.seed])
        return out.getvalue()


# --- hiding what a task asks about -----------------------------------------------------------
_NE_PARTS = {"omega": "omega", "alpha": "alpha", "ac": "a_c", "f": "f", "tau": "tau"}


def data_keys(name: str) -> tuple[str, ...]:
    """The ``data-k`` keys under which the app's panels show a live quantity.

    >>> data_keys("d12"), data_keys("g2"), data_keys("f3x")
    (('d12', 'd12_'), ('g2', 'gq2'), ('f3x', 'ne_f3x'))
    """
    keys = [name, name + "_"] if re.fullmatch(r"(d|C)\d\d|u\d", name) else [name]
    if re.fullmatch(r"g\d", name):
        keys.append("gq" + name[1])
    m = re.fullmatch(r"(omega|alpha|ac|f|tau)(\d)([xyz])", name)
    if m:
        keys.append(f"ne_{_NE_PARTS[m.group(1)]}{m.group(2)}{m.group(3)}")
    keys += {"P": ["V"], "t": ["sim_t", "sim_time"], "drift": ["balance"]}.get(name, [])
    return tuple(keys)


def hide_style(names: frozenset[str] | set[str]) -> str:
    """One ``<style>`` element that hides the panels' numbers of ``names`` (empty: none), and
    for another arm than the seed's the derived formulas of those entries (``data-derived``)."""
    if not names:
        return ""
    sel = ",".join([f'[data-k="{html.escape(k)}"]' for n in sorted(names) for k in data_keys(n)]
                   + [f'[data-derived="{html.escape(n)}"]' for n in sorted(names)])
    return (f'<style data-lesson-hide="{html.escape(" ".join(sorted(names)))}">{sel}'
            "{visibility:hidden!important;color:transparent!important}</style>")


def _label(lesson: Lesson) -> str:
    return f"{lesson.number:02d} · {lesson.title}"


def _answer_status(task: Task, done: bool, feedback: str) -> str:
    """The status line of a number, formula or choice task: right, the feedback on the last
    try, or what to do."""
    if done:
        return ('<div class="rpr" data-lesson-status="pass"><span class="ok">✔ Correct'
                f'</span> {feedback}</div>')
    if feedback:
        return f'<div class="rpr" data-lesson-status="wrong">{feedback}</div>'
    how = {"number": "Type your answer above and press Enter.",
           "formula": "Type your formula above and press Enter."}.get(
               task.kind, "Pick an option above.")
    return (f'<div class="rpr" data-lesson-status="open"><span class="note">{how}'
            '</span></div>')


class LessonsPanel:
    """The Lessons folder of one tab."""

    def __init__(self, session: Session, lessons: list[Lesson], *, expand: bool = False) -> None:
        self.session = session
        self.lessons = lessons
        self.by_label = {_label(x): x for x in lessons}
        self.lock = threading.RLock()
        self.progress = Progress()
        self.lesson: Lesson | None = None
        self.index = 0
        self.hints_shown = 0
        self.solution_shown = False
        self.feedback = ""  # result of the last typed answer / choice
        self._status = ""
        self.hidden: frozenset[str] = frozenset()  # hidden until the answer is committed
        self.view_before: dict[str, bool] = {}  # 3D layers turned off while hidden
        self.order: list[int] = []  # the shown order of a choice task's options
        self.choice_closed = False  # no more picks for this choice task
        self.frozen: Any = None  # (lesson name, step, seed) -> live quantities of the answer
        # While a step's set-up is being applied the state is half old, half new: no checking
        # (a check could pass on the previous step's state and mark the new task done).
        self.applying = 0
        self.can_save = True
        gui = session.client.gui
        with gui.add_folder("Lessons", expand_by_default=expand) as folder:
            self.folder = folder
            self._add_lesson_view(gui)
            self._add_task_controls(gui)
            self._add_help(gui)
            self.prev_button = gui.add_button("◀ Previous step", visible=False)
            self.next_button = gui.add_button("Next step ▶", visible=False)
            self._add_progress_controls(gui)
        session.register_panel("lessons", folder)
        self._wire()
        session.add_listener(self._on_state)

    def _add_lesson_view(self, gui: GuiApi) -> None:
        """The hiding style, the lesson picker, the progress header and the step's text."""
        self.hide_html = gui.add_html("")
        self.pick = gui.add_dropdown("Lesson", (NO_LESSON, *self.by_label),
                                     initial_value=NO_LESSON,
                                     hint="Open a lesson; your progress is kept")
        self.header = gui.add_html("")
        self.body = gui.add_html(self._intro_html())

    def _add_task_controls(self, gui: GuiApi) -> None:
        """The task, the answer input or the choice buttons, and the live status line."""
        self.task_html = gui.add_html("", visible=False)
        self.answer = gui.add_text("Your answer", "", visible=False,
                                   hint="Type a number and press Enter")
        self.check_button = gui.add_button("Check answer", visible=False)
        self.choice = gui.add_button_group("Your choice", ("1", "2"), visible=False)
        self.status = gui.add_html("", visible=False)

    def _add_help(self, gui: GuiApi) -> None:
        """Hints, the worked solution, applying it, and a new instance of the task."""
        self.hint_button = gui.add_button("Hint", visible=False, icon=None)
        self.hints = gui.add_html("", visible=False)
        self.solution_button = gui.add_button("Show solution", visible=False)
        self.solution = gui.add_html("", visible=False)
        self.apply_button = gui.add_button("Apply solution", visible=False,
                                           hint="Put the app in the worked solution's state")
        self.instance_button = gui.add_button("Try a new instance", visible=False,
                                              hint="The same question on another arm")

    def _add_progress_controls(self, gui: GuiApi) -> None:
        """Downloading the student's progress, and the nickname the lecturer may see."""
        self.json_button = gui.add_button("Download progress (JSON)",
                                          hint="Your attempts, hints and solutions used")
        self.csv_button = gui.add_button("Download progress (CSV)",
                                         hint="One row per task, for a spreadsheet")
        self.nickname = gui.add_text("Nickname (optional)", "",
                                     hint="In a classroom the lecturer sees how many "
                                          "students are on each step; with a nickname, "
                                          "yours too. Empty: anonymous")

    def _wire(self) -> None:
        self.pick.on_update(self._on_pick)
        self.answer.on_update(self._on_answer)
        self.check_button.on_click(self._on_answer)
        self.choice.on_click(self._on_choice)
        self.hint_button.on_click(self._on_hint)
        self.solution_button.on_click(self._on_solution)
        self.apply_button.on_click(self._on_apply)
        self.instance_button.on_click(self._on_new_instance)
        self.json_button.on_click(lambda _: self.download("json"))
        self.csv_button.on_click(lambda _: self.download("csv"))
        self.nickname.on_update(self._on_nickname)
        self.prev_button.on_click(lambda _: self.go(-1))
        self.next_button.on_click(lambda _: self.go(+1))

    # --- opening lessons and steps ------------------------------------------------------
    def _intro_html(self) -> str:
        items = "".join(f"<li>{html.escape(x.title)}</li>" for x in self.lessons)
        return ('<div class="rpr"><p>Self-guided lessons on Problem 7.9. Each step sets the arm '
                'up, explains one idea and gives you a task that is checked live.</p>'
                f'<ol class="note">{items}</ol></div>')

    def open(self, lesson: Lesson, index: int | None = None, *, apply: bool = True) -> None:
        """Show ``lesson`` at step ``index`` (its saved step by default) and set the app up."""
        with self.lock:
            self.applying += 1
            self.lesson = lesson
            if index is None:
                index = self.progress.steps.get(lesson.name, 0)
            self.index = max(0, min(index, len(lesson.steps) - 1))
            self.progress.current = lesson.name
            self.progress.steps[lesson.name] = self.index
            label = _label(lesson)
            if self.pick.value != label:
                self.pick.value = label  # type: ignore[misc]
        try:
            self.hide_html.content = hide_style(self.hidden_for_step())  # before the scene
            if apply:
                self.apply_scene(full=True)
            self.show_step()
        finally:
            self._applied()
        self.save()

    def _applied(self) -> None:
        with self.lock:
            self.applying -= 1
        self.recheck()

    def go(self, delta: int) -> None:
        with self.lock:
            if self.lesson is None:
                return
            new = self.index + delta
            if not 0 <= new < len(self.lesson.steps):
                return
            self.applying += 1
            self.index = new
            self.progress.steps[self.lesson.name] = new
            has_setup = self.lesson.steps[new].setup is not None
        try:
            self.hide_html.content = hide_style(self.hidden_for_step())  # before the scene
            if has_setup:
                self.apply_scene()
            self.show_step()
        finally:
            self._applied()
        self.save()

    def apply_scene(self, *, full: bool = False) -> None:
        """Put the app in the state the current step describes (lessons.scene_at).

        On entering a step, only a step with its own set-up changes the app; ``full`` (opening
        a lesson) applies the state built up to this step even if the step itself has none.
        """
        with self.lock:
            lesson, index = self.lesson, self.index
        if lesson is None:
            return
        task = lesson.steps[index].task
        varied = task is not None and bool(task.vary)
        if not full and lesson.steps[index].setup is None and not varied:
            return
        self._apply(self.instance() if varied else scene_at(lesson, index))

    # --- seeds and frozen states ---------------------------------------------------------
    def seed(self) -> int:
        """The seed instances and option orders are drawn from: the class's (``--lesson-seed``)
        if the lecturer fixed one, else this student's (drawn once, kept with the progress)."""
        fixed = getattr(getattr(self.session.server, "config", None), "lesson_seed", None)
        if fixed is not None:
            return int(fixed)
        with self.lock:
            if self.progress.seed is None:
                self.progress.seed = random.SystemRandom().randrange(1, 1_000_000)
            return self.progress.seed

    def instance_seed(self) -> int:
        """This step's seed: the student's, moved on by each "Try a new instance"."""
        with self.lock:
            name = self.lesson.name if self.lesson is not None else ""
            extra = self.progress.count(self.progress.instances, name, self.index)
        return self.seed() + 7919 * extra

    def instance(self) -> Any:
        """The frozen state the current step's answer is judged at (``lessons.task_scene``)."""
        with self.lock:
            lesson, k = self.lesson, self.index
        assert lesson is not None
        return task_scene(lesson, k, self.instance_seed())

    def frozen_live(self) -> Mapping[str, float]:
        """The live quantities at that frozen state (computed once per step and instance)."""
        with self.lock:
            key = (self.lesson.name if self.lesson else "", self.index, self.instance_seed())
            if self.frozen is not None and self.frozen[0] == key:
                return self.frozen[1]
        live = evaluate_scene(replace(self.instance(), run=0.0, simulate=None))
        with self.lock:
            self.frozen = (key, live)
        return live

    def _apply(self, scene: Any) -> None:
        s = self.session
        try:
            s.reset_simulation()
            self._apply_arm(scene)
            s.set_state(q=scene.q, qd=scene.qd, qdd=scene.qdd)
            if scene.view:
                s.set_view(**scene.view)
            s.show_panels(None if scene.panels is None else {*scene.panels, "lessons"})
            if scene.simulate is not None:
                s.start_simulation(scene.simulate)
        except (ValueError, RuntimeError) as e:  # a lesson the checker would have refused
            s.notify("Lesson set-up failed", str(e), color="red")

    def _apply_arm(self, scene: Any) -> None:
        """Put the tab on the scene's arm: a lesson's ``arm:`` preset (``set_arm``), or the
        seed's RPR with the scene's parameters (back from another arm first)."""
        s = self.session
        if scene.seed_arm:
            params = RPRParams().replace(**scene.params)
            if s.state.arm.rpr is None:
                s.set_arm(seed_arm(params))
            else:
                s.set_params(params)
            return
        arm = scene.dh_arm()
        if s.state.arm != arm:
            s.set_arm(arm)

    def close_lesson(self) -> None:
        with self.lock:
            leaving = self.lesson
        if leaving is not None and not scene_at(leaving, 0).seed_arm:
            try:  # a lesson on another arm hands the tab back on the seed's RPR
                self.session.set_arm(seed_arm(RPRParams()))
            except (ValueError, RuntimeError) as e:
                self.session.notify("Lesson", str(e), color="red")
        with self.lock:
            self.lesson = None
            self.progress.current = None
        self.session.show_panels(None)
        self.show_step()
        self.save()

    # --- showing ------------------------------------------------------------------------
    def show_step(self) -> None:
        with self.lock:
            lesson, k = self.lesson, self.index
            self.hints_shown = 0
            self.solution_shown = False
            self.feedback = ""
            self._status = ""
            if lesson is not None:
                self.hints_shown = self.progress.count(self.progress.hints, lesson.name, k)
        if lesson is None:
            self._show_no_lesson()
            return
        task = lesson.steps[k].task
        self.body.content = self._step_html(lesson, k)
        self.answer.value = ""  # type: ignore[misc]
        self.set_hidden(self.hidden_for_step())
        if task is not None:
            self.task_html.content = self._task_html(lesson, task)
            if task.kind == "choice":
                self.choice.options = tuple(str(i + 1) for i in range(len(task.options)))
        self._show_task_controls(task)
        self._show_help(task)
        self.prev_button.visible = True
        self.next_button.visible = True
        self.prev_button.disabled = k == 0
        self.next_button.disabled = k == len(lesson.steps) - 1
        self.update_header()
        self.recheck()

    def hidden_for_step(self) -> frozenset[str]:
        """What the current step's task asks about, hidden until its answer is committed.

        Opening a lesson or a step sets the panels' hiding style to it before the step's scene
        is applied, and ``show_step`` then hides it everywhere (``set_hidden``): a new arm's
        panels may draw at once (a cached derivation), and a hidden formula must not flash."""
        with self.lock:
            lesson, k = self.lesson, self.index
        task = lesson.steps[k].task if lesson is not None else None
        committed = (lesson is not None
                     and k in self.progress.committed.get(lesson.name, set()))
        return frozenset(task.hide) if task is not None and not committed else frozenset()

    def _show_no_lesson(self) -> None:
        """The list of lessons, and none of a step's controls."""
        self.header.content = ""
        self.body.content = self._intro_html()
        for w in (self.task_html, self.answer, self.check_button, self.choice, self.status,
                  self.hint_button, self.hints, self.solution_button, self.solution,
                  self.apply_button, self.instance_button, self.prev_button, self.next_button):
            w.visible = False
        self.set_hidden(frozenset())

    def _step_html(self, lesson: Lesson, k: int) -> str:
        """Step ``k``'s title and text; the lesson's goals and introduction before the first,
        a note after the last."""
        step = lesson.steps[k]
        intro = ""
        if k == 0:
            goals = "".join(f"<li>{render_inline(lesson.path, g)}</li>" for g in lesson.goals)
            intro = (f'<div class="box"><strong>Goals</strong><ul>{goals}</ul></div>'
                     + (render(lesson.path, lesson.intro) if lesson.intro else ""))
        last = ""
        if k == len(lesson.steps) - 1:
            last = ('<p class="note">This is the last step of the lesson. Pick the next lesson '
                    'in the list above.</p>')
        return (f'<div class="rpr" data-lesson-step="{k + 1}">{intro}'
                f'<h3>Step {k + 1}: {render_inline(lesson.path, step.title)}</h3>'
                f'{render(lesson.path, step.text)}{last}</div>')

    def _task_html(self, lesson: Lesson, task: Task) -> str:
        """The task's prompt (with a choice's options in the student's order), the
        predict-first note while values are hidden, and the student's instance seed."""
        prompt = render(lesson.path, task.prompt)
        if task.kind == "choice":
            order = option_order(task, self.seed())
            with self.lock:
                self.order = order
            opts = "".join(f'<li data-option="{i + 1}">'
                           f"{render_inline(lesson.path, task.options[i])}</li>"
                           for i in order)
            prompt += f"<ol>{opts}</ol>"
        seed_note = ""
        if task.vary or (task.kind == "choice" and task.shuffle):
            seed_note = (f'<div class="note" data-lesson-seed="{self.instance_seed()}">'
                         f"Your instance: seed {self.instance_seed()}</div>")
        predict = ('<div class="note">Predict first: the panels show the asked-for values '
                   "once you have answered.</div>" if self.hidden else "")
        return (f'<div class="rpr box" data-lesson-task="{task.kind}">'
                f"<strong>Task</strong> {prompt}{predict}{seed_note}</div>")

    def _show_task_controls(self, task: Task | None) -> None:
        """The answer input for a number or a formula, the buttons for a choice, the status."""
        typed = task is not None and task.kind in ("number", "formula")
        self.task_html.visible = task is not None
        self.answer.visible = self.check_button.visible = typed
        self.answer.disabled = False
        if task is not None and task.kind == "formula":
            self.answer.hint = "Type a formula in q1, qd1, qdd1, m3, lc3, … and press Enter"
        elif typed:
            self.answer.hint = "Type a number and press Enter"
        self.choice.visible = task is not None and task.kind == "choice"
        with self.lock:
            self.choice_closed = False
        self.status.visible = task is not None

    def _show_help(self, task: Task | None) -> None:
        """The hint button and the hints already asked for; no solution until offered."""
        self.hint_button.visible = task is not None and bool(task.hints)
        self.hint_button.disabled = False
        self.hints.content = ""
        self.hints.visible = False
        if task is not None and self.hints_shown:
            self.show_hints(task)
        self.solution.content = ""
        self.solution.visible = False
        self.apply_button.visible = False
        self.instance_button.visible = False
        self.offer_solution()

    def set_hidden(self, names: frozenset[str]) -> None:
        """Hide ``names`` from the panels and the 3D labels (empty: show everything again)."""
        with self.lock:
            if names == self.hidden:
                return
            self.hidden = names
            restore, self.view_before = self.view_before, {}
        self.hide_html.content = hide_style(names)
        view = dict(getattr(self.session.state, "view", {}) or {})
        off = {layer: bool(view.get(layer)) for layer, shown in VIEW_SHOWS.items()
               if shown & names and view.get(layer)}
        changes = {**{k: v for k, v in restore.items() if k not in off}, **dict.fromkeys(off,
                                                                                         False)}
        with self.lock:
            self.view_before = {**{k: v for k, v in restore.items() if k in off}, **off}
        if changes:
            try:
                self.session.set_view(**changes)
            except (ValueError, AttributeError):
                pass

    def offer_solution(self) -> None:
        """"Show solution" only after an attempt or once every hint is out."""
        task = self._task()
        with self.lock:
            if self.lesson is None or task is None:
                return
            tries = self.progress.count(self.progress.attempts, self.lesson.name, self.index)
            offered = tries > 0 or self.hints_shown >= len(task.hints)
        self.solution_button.visible = offered

    def update_header(self) -> None:
        with self.lock:
            lesson, k = self.lesson, self.index
            if lesson is None:
                return
            done = self.progress.done.get(lesson.name, set())
        n_tasks = sum(s.task is not None for s in lesson.steps)
        n_done = sum(1 for i, s in enumerate(lesson.steps) if s.task is not None and i in done)
        pct = 100.0 * (k + 1) / len(lesson.steps)
        complete = n_tasks > 0 and n_done == n_tasks
        badge = ' · <span class="ok">lesson complete ✔</span>' if complete else ""
        self.header.content = (
            f'<div class="rpr" data-lesson="{html.escape(lesson.name)}" '
            f'data-lesson-progress="{n_done}/{n_tasks}">'
            f'<strong>{html.escape(lesson.title)}</strong><br>'
            f'<span class="note">Step {k + 1} of {len(lesson.steps)} · '
            f'{n_done} of {n_tasks} tasks done{badge}</span>'
            f'<div style="height:6px;border-radius:3px;background:rgba(128,128,128,.25);'
            f'margin-top:.25em"><div style="height:6px;border-radius:3px;width:{pct:.0f}%;'
            f'background:#2f9e44"></div></div></div>')

    # --- checking -----------------------------------------------------------------------
    def live(self) -> Mapping[str, float]:
        """The live quantities of what the tab shows now (simulation values while one runs)."""
        snap = self.session.last_snapshot
        state = self.session.state  # the latest state, even before it is drawn
        sim = None
        info = getattr(snap, "sim", None)
        if info is not None and info.active:
            sim = SimValues(t=info.t, work=info.work, E0=info.energy0, lost=info.energy_lost,
                            events=info.events)
        if state.arm.rpr is None:  # another arm: its own names (lessons.arm_names)
            return arm_live(state.arm, state.q, state.qd, state.qdd)
        if snap is not None and snap.state is state:  # the display's quantities: drawn now
            return live_view(snap, sim)
        return live_view(quantities_at(state.q, state.qd, state.qdd, state.params), sim)

    def _on_state(self, _session: Any) -> None:
        self.enforce_hidden()
        self.recheck()

    def enforce_hidden(self) -> None:
        """Keep the 3D layers that would label a hidden quantity off when the student turns
        them on. (Not while the tab follows the lecturer: changing the view would detach it;
        the lecturer's view is the class's.)"""
        with self.lock:
            names = self.hidden
            if not names or self.applying:
                return
        classroom = self.session.registry.get(CLASSROOM)
        if classroom is not None and classroom.following():
            return
        view = dict(getattr(self.session.state, "view", {}) or {})
        on = [layer for layer, shown in VIEW_SHOWS.items() if shown & names and view.get(layer)]
        if not on:
            return
        with self.lock:
            for layer in on:
                self.view_before[layer] = True
        try:
            self.session.set_view(**dict.fromkeys(on, False))
        except (ValueError, AttributeError):
            pass

    def recheck(self) -> None:
        """Re-evaluate the current task against the live state and show the result.

        An unmet check shows no values: reading them would let a student hill-climb one slider
        without any formula.
        """
        with self.lock:
            lesson, k = self.lesson, self.index
            feedback = self.feedback
            if self.applying:
                return
        if lesson is None or lesson.steps[k].task is None:
            return
        task = lesson.steps[k].task
        assert task is not None
        done = k in self.progress.done.get(lesson.name, set())
        if task.kind == "condition":
            status = self._condition_status(task, done)
        else:
            status = _answer_status(task, done, feedback)
        with self.lock:
            if status == self._status:
                return
            self._status = status
        self.status.content = status

    def _condition_status(self, task: Task, done: bool) -> str:
        """Whether a check: task's condition holds at the live state (the task is done the
        first time it does)."""
        assert task.check is not None
        live = self.live()
        try:
            holds = bool(task.check.evaluate(live))
        except ExpressionError:
            holds = False
        if holds and not done:
            self.mark_done()
            done = True
        if holds:
            return ('<div class="rpr" data-lesson-status="pass"><span class="ok">✔ '
                    'Check passed</span> — well done. Go on with “Next step”.</div>')
        if done:
            return ('<div class="rpr" data-lesson-status="done"><span class="ok">✔ Done'
                    '</span> <span class="note">(the check does not hold at the current '
                    'state any more)</span></div>')
        return ('<div class="rpr" data-lesson-status="open"><span class="bad">✗ Not '
                'yet</span> — the check is live: keep going.</div>')

    def mark_done(self) -> None:
        with self.lock:
            if self.lesson is None:
                return
            self.progress.done.setdefault(self.lesson.name, set()).add(self.index)
        self.update_header()
        self.save()

    def _task(self) -> Task | None:
        with self.lock:
            if self.lesson is None:
                return None
            return self.lesson.steps[self.index].task

    def _attempt(self) -> int:
        """Record one attempt at the current task; returns how many there have been."""
        with self.lock:
            if self.lesson is None:
                return 0
            n = self.progress.bump(self.progress.attempts, self.lesson.name, self.index)
        self.offer_solution()
        return n

    def commit(self, task: Task) -> str:
        """The student has committed an answer: reveal what was hidden, and explain."""
        with self.lock:
            if self.lesson is None:
                return ""
            self.progress.committed.setdefault(self.lesson.name, set()).add(self.index)
            path = self.lesson.path
        was_hidden = bool(self.hidden)
        self.set_hidden(frozenset())
        if task.vary:
            self.instance_button.visible = True
        if not was_hidden:
            return ""
        explain = render(path, task.explain) if task.explain else ""
        return (f'<div class="note" data-lesson-revealed="1">The panels show the values now.'
                f"</div>{explain}")

    def _on_answer(self, event: Any) -> None:
        task = self._task()
        if task is None or task.kind not in ("number", "formula") or self.answer.disabled:
            return
        text = str(self.answer.value)
        if not text.strip():
            return
        if task.kind == "formula":
            self._on_formula(task, text)
            return
        assert task.answer is not None
        try:
            value = parse_number(text)
        except ValueError as e:  # not an attempt: nothing was committed
            self._answered(False, f'<span class="bad">{html.escape(str(e))}</span>')
            return
        try:
            expected = float(task.answer.evaluate(self.frozen_live()))
        except (ValueError, RuntimeError, ExpressionError) as e:
            self._answered(False, f'<span class="bad">{html.escape(str(e))}</span>')
            return
        self._attempt()
        shown = html.escape(_shown(text.strip()))
        hidden = bool(self.hidden)
        right = task.accepts(value, expected)
        reveal = self.commit(task)
        if right:
            self._answered(True, f"— {shown} is right (the value at this step's state is "
                                 f"{expected:.6g}).{reveal}")
        elif hidden:
            # predict, then see: a second try after the values are on screen proves nothing
            self.answer.disabled = True
            more = (" “Try a new instance” asks the same on another arm." if task.vary
                    else "")
            self._answered(False, f'<span class="bad">✗ {shown} is not right</span> — the '
                                  f"value at this step's state is {expected:.6g}.{more}{reveal}")
        else:
            self._answered(False, f'<span class="bad">✗ {shown} is not '
                                  'right</span> — try again, or ask for a hint.')

    def _on_formula(self, task: Task, text: str) -> None:
        with self.lock:
            lesson, k = self.lesson, self.index
        if lesson is None:
            return
        verdict = judge_formula(task, scene_at(lesson, k), text)
        if not verdict.latex:  # malformed: say what is wrong, nothing is committed
            self._answered(False, f'<span class="bad">✗ {html.escape(verdict.message)}</span>')
            return
        try:
            typed = to_mathml(verdict.latex, display=False)
        except MathError:
            typed = f"<code>{html.escape(_shown(text.strip()))}</code>"
        self._attempt()
        reveal = self.commit(task)
        echo = f'<div data-lesson-typed="1">You typed {typed}</div>'
        if verdict.ok:
            self._answered(True, f"— {html.escape(verdict.message)}.{echo}{reveal}")
        else:
            self._answered(False, f'<span class="bad">✗ {html.escape(verdict.message)}</span>'
                                  f"{echo}{reveal}")

    def _on_choice(self, event: Any) -> None:
        task = self._task()
        if task is None or task.kind != "choice" or self.choice_closed:
            return
        with self.lock:
            order = self.order or list(range(len(task.options)))
            path = self.lesson.path if self.lesson is not None else ""
        try:
            shown_at = int(str(self.choice.value))
            picked = order[shown_at - 1]  # 0-based index in the file
        except (ValueError, IndexError):
            return
        n = self._attempt()
        allowed = max(1, len(task.options) - 2)  # 3 options: one try; 4: two; ...
        said = (render_inline(path, task.feedback[picked])
                if task.feedback and task.feedback[picked] else "")
        said = f" {said}" if said else ""
        right_at = order.index(task.solution - 1) + 1
        if picked == task.solution - 1:
            self.commit(task)
            self._answered(True, f"— option {shown_at}.{said}")
        elif n >= allowed:
            self.close_choice()
            reveal = self.commit(task)
            right = (render_inline(path, task.feedback[task.solution - 1])
                     if task.feedback and task.feedback[task.solution - 1] else "")
            self._answered(False, f'<span class="bad">✗ Option {shown_at} is not right.'
                                  f"</span>{said} The right one is option {right_at}. {right}"
                                  f"{reveal}")
        else:
            self._answered(False, f'<span class="bad">✗ Option {shown_at} is not right.'
                                  f"</span>{said} One more try.")

    def close_choice(self) -> None:
        """No more picks (viser's button groups cannot be disabled: the buttons go)."""
        with self.lock:
            self.choice_closed = True
        self.choice.visible = False

    def _answered(self, right: bool, feedback: str) -> None:
        with self.lock:
            self.feedback = feedback
        if right:
            self.mark_done()
        else:
            self.save()
        self.recheck()

    def _on_new_instance(self, _event: Any) -> None:
        with self.lock:
            if self.lesson is None:
                return
            self.progress.bump(self.progress.instances, self.lesson.name, self.index)
            self.progress.committed.get(self.lesson.name, set()).discard(self.index)
            self.applying += 1
        try:
            self.apply_scene()
            self.show_step()
        finally:
            self._applied()
        self.save()

    def show_hints(self, task: Task) -> None:
        with self.lock:
            n = self.hints_shown
            path = self.lesson.path if self.lesson is not None else ""
        items = "".join(f'<li data-lesson-hint="{i + 1}">{render_inline(path, h)}</li>'
                        for i, h in enumerate(task.hints[:n]))
        self.hints.content = f'<div class="rpr"><strong>Hints</strong><ol>{items}</ol></div>'
        self.hints.visible = True
        self.hint_button.disabled = n >= len(task.hints)

    def _on_hint(self, _event: Any) -> None:
        task = self._task()
        if task is None:
            return
        with self.lock:
            self.hints_shown = min(self.hints_shown + 1, len(task.hints))
            if self.lesson is not None:
                self.progress.bump(self.progress.hints, self.lesson.name, self.index,
                                   to=self.hints_shown)
        self.show_hints(task)
        self.offer_solution()
        self.save()

    def _used_solution(self) -> None:
        with self.lock:
            if self.lesson is None:
                return
            self.progress.solutions.setdefault(self.lesson.name, set()).add(self.index)
        self.save()

    def _on_solution(self, _event: Any) -> None:
        task = self._task()
        if task is None or not self.solution_button.visible:
            return
        with self.lock:
            self.solution_shown = True
            path = self.lesson.path if self.lesson is not None else ""
        self._used_solution()
        self.commit(task)
        if task.kind == "choice":
            self.close_choice()
        if task.kind == "number":
            if task.vary:
                try:
                    assert task.answer is not None
                    value = float(task.answer.evaluate(self.frozen_live()))
                except Exception:  # shown best effort; the checker proved the set-up's value
                    value = float(task.solution)
                what = f"<p>The answer for your instance: <strong>{value:.6g}</strong></p>"
            else:
                what = (f"<p>The answer at the step's set-up: <strong>{task.solution:.6g}"
                        "</strong></p>")
            self.answer.disabled = True
        elif task.kind == "formula":
            try:
                ml = to_mathml(to_latex(task.solution.text), display=True)
            except (MathError, ValueError):
                ml = f"<code>{html.escape(task.solution.text)}</code>"
            what = f"<p>A formula that is right: {ml}</p>"
            self.answer.disabled = True
        elif task.kind == "choice":
            with self.lock:
                order = self.order or list(range(len(task.options)))
            what = (f"<p>The right option: <strong>{order.index(task.solution - 1) + 1}"
                    "</strong></p>")
        else:
            what = "<p>“Apply solution” puts the app in a state that passes the check.</p>"
        explain = render(path, task.explain) if task.explain else ""
        self.solution.content = (f'<div class="rpr box" data-lesson-solution="1">'
                                 f'<strong>Worked solution</strong>{what}{explain}</div>')
        self.solution.visible = True
        self.apply_button.visible = task.kind == "condition"

    def _on_apply(self, _event: Any) -> None:
        with self.lock:
            lesson, k = self.lesson, self.index
            if lesson is None or lesson.steps[k].task is None or not self.solution_shown:
                return
            self.applying += 1
        self._used_solution()
        try:
            self._apply(solution_scene(lesson, k))
        finally:
            self._applied()

    def _on_nickname(self, event: Any) -> None:
        if getattr(event, "client", None) is None:  # our own assignment in restore()
            return
        with self.lock:
            self.progress.nickname = str(self.nickname.value).strip()[:NICKNAME_CHARS]
        self.save()

    def tell_classroom(self) -> None:
        """Let the lecturer's live counts know (classroom mode only)."""
        classroom = self.session.registry.get(CLASSROOM)
        if classroom is not None:
            classroom.lessons_changed()

    def position(self) -> tuple[Lesson | None, int]:
        """(open lesson or None, step index), read together (the classroom hub)."""
        with self.lock:
            return self.lesson, int(self.index)

    def standing(self) -> tuple[Lesson | None, int, dict[str, set[int]], str]:
        """(open lesson, step index, solved steps per lesson, nickname or ""): what the
        lecturer's live counts show of this student."""
        with self.lock:
            return (self.lesson, int(self.index),
                    {k: set(v) for k, v in self.progress.done.items()},
                    self.progress.nickname)

    def download(self, fmt: str) -> None:
        """Send this student's progress to their browser as a file (JSON or CSV)."""
        with self.lock:
            data = (self.progress.to_json() if fmt == "json"
                    else self.progress.to_csv(self.lessons))
        try:
            self.session.client.send_file_download(f"rpr-lab-progress.{fmt}",
                                                   data.encode("utf-8"))
        except Exception as e:  # a closing tab
            print(f"[rpr-lab] lessons: could not send progress: {e!r}", file=sys.stderr)

    def _on_pick(self, event: Any) -> None:
        if event.client is None:  # our own assignment in open()
            return
        lesson = self.by_label.get(str(self.pick.value))
        if lesson is None:
            self.close_lesson()
        elif lesson is not self.lesson:
            self.open(lesson)

    # --- persistence --------------------------------------------------------------------
    def save(self) -> None:
        with self.lock:
            can_save, data = self.can_save, self.progress.to_json()
        if not can_save:
            self.tell_classroom()
            return
        try:
            self.session.client.local_storage.set_item(STORAGE_KEY, data)
        except Exception as e:  # a closing tab; progress is best effort
            print(f"[rpr-lab] lessons: could not save progress: {e!r}", file=sys.stderr)
        self.tell_classroom()

    def restore(self, wanted: str | None, stored: Any = _UNREAD) -> None:
        """Read saved progress from the browser, then open ``wanted`` or the saved lesson.

        ``stored`` is the saved JSON if the caller has read it already (``_UNREAD`` if not).
        If the browser cannot be read, nothing is saved from this tab either: saving would
        overwrite progress that is still there.
        """
        if stored is _UNREAD:
            try:
                stored = self.session.client.local_storage.get_item(STORAGE_KEY, timeout=30.0)
            except Exception:  # localStorage blocked, or the tab left already
                stored = None
                with self.lock:
                    self.can_save = False
        progress = Progress.from_json(stored)
        with self.lock:
            self.progress = progress
        self.seed()  # drawn once per browser, kept with the progress
        if progress.nickname:
            self.nickname.value = progress.nickname  # type: ignore[misc]
        target = None
        if wanted:
            try:
                target = find_lesson(wanted, self.lessons)
            except ValueError as e:
                self.session.notify("Lesson not found", str(e), color="red")
        elif progress.current:
            target = next((x for x in self.lessons if x.name == progress.current), None)
        if target is not None:
            self.open(target)


def _read_stored(session: Session, timeout: float) -> Any:
    """The saved progress JSON from the tab's localStorage (None if absent), or ``_UNREAD``."""
    try:
        return session.client.local_storage.get_item(STORAGE_KEY, timeout=timeout)
    except Exception:
        return _UNREAD


def build(session: Session) -> None:
    """Add the Lessons folder; restore saved progress (and ``--lesson``) in the background.

    Without ``--lesson`` the saved progress is read first (briefly: a viser folder can only be
    expanded when it is made), so that a tab reloaded in the middle of a lesson shows the
    Lessons panel open.
    """
    wanted = getattr(getattr(session.server, "config", None), "lesson", None)
    stored: Any = _UNREAD if wanted else _read_stored(session, timeout=3.0)
    resuming = stored is not _UNREAD and Progress.from_json(stored).current is not None
    panel = LessonsPanel(session, shipped_lessons(), expand=bool(wanted) or resuming)
    session.registry.add(LESSONS, panel)
    threading.Thread(target=panel.restore, args=(wanted, stored), name="lessons-restore",
                     daemon=True).start()
