"""Lessons panel: pick a lesson, walk its steps, do its tasks with live feedback.

The lesson files, their checks and the live quantities live in the ``lessons`` package (no viser);
this module only shows them and applies their set-ups through the ``Session`` API. A condition
task is re-checked after every display update (``session.add_listener``); a numeric answer is
typed and checked on Enter or "Check answer"; a multiple choice is one button per option.

Progress (the open lesson, its step, the tasks done) survives a page reload: it is written to the
browser's localStorage through viser's ``client.local_storage`` and read back when the tab
connects again. (``add_html`` content is set with innerHTML, so a script in the page could not do
this; the round trip goes through the websocket instead.) ``rpr-lab --lesson NAME`` opens that
lesson in every new tab.
"""

from __future__ import annotations

import html
import json
import math
import sys
import threading
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

from rpr_core._excerpt import EXCERPT_CHARS, excerpt

if TYPE_CHECKING:
    from app.session import Session
    from lessons import Lesson, Task

__all__ = ["STORAGE_KEY", "LessonsPanel", "Progress", "build", "parse_answer"]

STORAGE_KEY = "rpr-lab.lessons"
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
            from lessons import load_all

            _lessons_cache = load_all(check_math=False)
        return _lessons_cache


def render(key: str, text: str) -> str:
    """Lesson Markdown + LaTeX as HTML with MathML (cached); an error shows inline."""
    from lessons.render import MathError, to_html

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


def parse_answer(text: str) -> float:
    """A typed numeric answer: ``"2.5"``, ``"−1.25"``, ``"1,38"``, ``"1e-3"``.

    >>> parse_answer(" −1,5 ")
    -1.5
    >>> parse_answer("1" + "0" * 400)
    Traceback (most recent call last):
    ...
    ValueError: '10000000000000000000000000000000000000… (403 characters) is not a finite number
    """
    t = text.strip().replace("\u2212", "-").replace(",", ".").replace(" ", "")
    try:
        v = float(t)
    except ValueError:
        raise ValueError(f"{excerpt(text.strip())} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{excerpt(text.strip())} is not a finite number")
    return v


def _shown(answer: str) -> str:
    """A typed answer as the feedback quotes it: as typed, or an excerpt when it is long."""
    return answer if len(answer) <= EXCERPT_CHARS else excerpt(answer)


@dataclass
class Progress:
    """Which lesson is open, at which step, and which steps' tasks are done (per lesson)."""

    current: str | None = None
    steps: dict[str, int] = field(default_factory=dict)
    done: dict[str, set[int]] = field(default_factory=dict)

    def to_json(self) -> str:
        return json.dumps({"v": 1, "current": self.current, "steps": self.steps,
                           "done": {k: sorted(v) for k, v in self.done.items()}},
                          sort_keys=True)

    @classmethod
    def from_json(cls, text: str | None) -> Progress:
        """Progress from stored JSON; anything malformed gives empty progress."""
        if not text:
            return cls()
        try:
            data = json.loads(text)
            current = data.get("current")
            steps = {str(k): int(v) for k, v in dict(data.get("steps", {})).items()}
            done = {str(k): {int(i) for i in v} for k, v in dict(data.get("done", {})).items()}
            if current is not None and not isinstance(current, str):
                raise ValueError("current")
        except (ValueError, TypeError, AttributeError, OverflowError, RecursionError):
            return cls()  # OverflowError: int(1e400); RecursionError: [[[[...]]]]
        return cls(current=current, steps=steps, done=done)


def _values_now(names: frozenset[str], live: Mapping[str, float]) -> str:
    """The live values a check reads (not the arm's fixed parameters), e.g. "now: d12 = -0.1683"."""
    from rpr_core import RPRParams

    fixed = set(RPRParams.field_names())
    parts = []
    for n in sorted(names - fixed):
        try:
            parts.append(f"<code>{html.escape(n)}</code> = {live[n]:.4g}")
        except KeyError:
            parts.append(f"<code>{html.escape(n)}</code> —")
    return f'<br><span class="note">now: {", ".join(parts)}</span>' if parts else ""


def _label(lesson: Lesson) -> str:
    return f"{lesson.number:02d} · {lesson.title}"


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
        # While a step's set-up is being applied the state is half old, half new: no checking
        # (a check could pass on the previous step's state and mark the new task done).
        self.applying = 0
        self.can_save = True
        gui = session.client.gui
        with gui.add_folder("Lessons", expand_by_default=expand) as folder:
            self.folder = folder
            self.pick = gui.add_dropdown("Lesson", (NO_LESSON, *self.by_label),
                                         initial_value=NO_LESSON,
                                         hint="Open a lesson; your progress is kept")
            self.header = gui.add_html("")
            self.body = gui.add_html(self._intro_html())
            self.task_html = gui.add_html("", visible=False)
            self.answer = gui.add_text("Your answer", "", visible=False,
                                       hint="Type a number and press Enter")
            self.check_button = gui.add_button("Check answer", visible=False)
            self.choice = gui.add_button_group("Your choice", ("1", "2"), visible=False)
            self.status = gui.add_html("", visible=False)
            self.hint_button = gui.add_button("Hint", visible=False, icon=None)
            self.hints = gui.add_html("", visible=False)
            self.solution_button = gui.add_button("Show solution", visible=False)
            self.solution = gui.add_html("", visible=False)
            self.apply_button = gui.add_button("Apply solution", visible=False,
                                               hint="Put the app in the worked solution's state")
            self.prev_button = gui.add_button("◀ Previous step", visible=False)
            self.next_button = gui.add_button("Next step ▶", visible=False)
        session.register_panel("lessons", folder)
        self.pick.on_update(self._on_pick)
        self.answer.on_update(self._on_answer)
        self.check_button.on_click(self._on_answer)
        self.choice.on_click(self._on_choice)
        self.hint_button.on_click(self._on_hint)
        self.solution_button.on_click(self._on_solution)
        self.apply_button.on_click(self._on_apply)
        self.prev_button.on_click(lambda _: self.go(-1))
        self.next_button.on_click(lambda _: self.go(+1))
        session.add_listener(self._on_state)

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
        from lessons import scene_at

        with self.lock:
            lesson, index = self.lesson, self.index
        if lesson is None:
            return
        if not full and lesson.steps[index].setup is None:
            return
        self._apply(scene_at(lesson, index))

    def _apply(self, scene: Any) -> None:
        from rpr_core import RPRParams

        s = self.session
        try:
            s.reset_simulation()
            s.set_params(RPRParams().replace(**scene.params))
            s.set_state(q=scene.q, qd=scene.qd, qdd=scene.qdd)
            if scene.view:
                s.set_view(**scene.view)
            s.show_panels(None if scene.panels is None else {*scene.panels, "lessons"})
            if scene.simulate is not None:
                s.start_simulation(scene.simulate)
        except (ValueError, RuntimeError) as e:  # a lesson the checker would have refused
            s.notify("Lesson set-up failed", str(e), color="red")

    def close_lesson(self) -> None:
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
        widgets = (self.task_html, self.answer, self.check_button, self.choice, self.status,
                   self.hint_button, self.hints, self.solution_button, self.solution,
                   self.apply_button, self.prev_button, self.next_button)
        if lesson is None:
            self.header.content = ""
            self.body.content = self._intro_html()
            for w in widgets:
                w.visible = False
            return
        step = lesson.steps[k]
        task = step.task
        intro = ""
        if k == 0:
            goals = "".join(f"<li>{render_inline(lesson.path, g)}</li>" for g in lesson.goals)
            intro = (f'<div class="box"><strong>Goals</strong><ul>{goals}</ul></div>'
                     + (render(lesson.path, lesson.intro) if lesson.intro else ""))
        last = ""
        if k == len(lesson.steps) - 1:
            last = ('<p class="note">This is the last step of the lesson. Pick the next lesson '
                    'in the list above.</p>')
        self.body.content = (f'<div class="rpr" data-lesson-step="{k + 1}">{intro}'
                             f'<h3>Step {k + 1}: {render_inline(lesson.path, step.title)}</h3>'
                             f'{render(lesson.path, step.text)}{last}</div>')
        self.answer.value = ""  # type: ignore[misc]
        if task is not None:
            prompt = render(lesson.path, task.prompt)
            if task.kind == "choice":
                opts = "".join(f"<li>{render_inline(lesson.path, o)}</li>"
                               for o in task.options)
                prompt += f"<ol>{opts}</ol>"
            self.task_html.content = (f'<div class="rpr box" data-lesson-task="{task.kind}">'
                                      f'<strong>Task</strong> {prompt}</div>')
            if task.kind == "choice":
                self.choice.options = tuple(str(i + 1) for i in range(len(task.options)))
        self.task_html.visible = task is not None
        self.answer.visible = self.check_button.visible = (task is not None
                                                          and task.kind == "number")
        self.choice.visible = task is not None and task.kind == "choice"
        self.status.visible = task is not None
        self.hint_button.visible = task is not None and bool(task.hints)
        self.hint_button.disabled = False
        self.hints.content = ""
        self.hints.visible = False
        self.solution_button.visible = task is not None
        self.solution.content = ""
        self.solution.visible = False
        self.apply_button.visible = False
        self.prev_button.visible = True
        self.next_button.visible = True
        self.prev_button.disabled = k == 0
        self.next_button.disabled = k == len(lesson.steps) - 1
        self.update_header()
        self.recheck()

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
        from lessons import SimValues, live_quantities

        snap = self.session.last_snapshot
        state = self.session.state  # the latest state, even before it is drawn
        sim = None
        info = getattr(snap, "sim", None)
        if info is not None and info.active:
            sim = SimValues(t=info.t, work=info.work, E0=info.energy0, lost=info.energy_lost,
                            events=info.events)
        return live_quantities(state.q, state.qd, state.qdd, state.params, sim)

    def _on_state(self, _session: Any) -> None:
        self.recheck()

    def recheck(self) -> None:
        """Re-evaluate the current task against the live state and show the result."""
        from lessons import ExpressionError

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
            assert task.check is not None
            live = self.live()
            try:
                holds = bool(task.check.evaluate(live))
                why = ""
            except ExpressionError as e:
                holds, why = False, str(e)
            now = _values_now(task.check.names, live)
            if holds and not done:
                self.mark_done()
                done = True
            if holds:
                status = ('<div class="rpr" data-lesson-status="pass"><span class="ok">✔ '
                          'Check passed</span> — well done. Go on with “Next step”.</div>')
            elif done:
                status = ('<div class="rpr" data-lesson-status="done"><span class="ok">✔ Done'
                          '</span> <span class="note">(the check does not hold at the current '
                          'state any more)</span></div>')
            else:
                extra = f' <span class="note">({html.escape(why)})</span>' if why else ""
                status = ('<div class="rpr" data-lesson-status="open"><span class="bad">✗ Not '
                          f'yet</span> — the check is live: keep going.{extra}{now}</div>')
        elif done:
            status = ('<div class="rpr" data-lesson-status="pass"><span class="ok">✔ Correct'
                      f'</span> {feedback}</div>')
        elif feedback:
            status = f'<div class="rpr" data-lesson-status="wrong">{feedback}</div>'
        else:
            how = ("Type your answer above and press Enter." if task.kind == "number"
                   else "Pick an option above.")
            status = (f'<div class="rpr" data-lesson-status="open"><span class="note">{how}'
                      '</span></div>')
        with self.lock:
            if status == self._status:
                return
            self._status = status
        self.status.content = status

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

    def _on_answer(self, event: Any) -> None:
        from lessons import ExpressionError

        task = self._task()
        if task is None or task.kind != "number" or task.answer is None:
            return
        text = str(self.answer.value)
        if not text.strip():
            return
        try:
            value = parse_answer(text)
            expected = float(task.answer.evaluate(self.live()))
        except (ValueError, ExpressionError) as e:
            self._answered(False, f'<span class="bad">{html.escape(str(e))}</span>')
            return
        shown = html.escape(_shown(text.strip()))
        if task.accepts(value, expected):
            self._answered(True, f"— {shown} is right.")
        else:
            self._answered(False, f'<span class="bad">✗ {shown} is not '
                                  'right</span> — try again, or ask for a hint.')

    def _on_choice(self, event: Any) -> None:
        task = self._task()
        if task is None or task.kind != "choice":
            return
        picked = str(self.choice.value)
        if picked == str(task.solution):
            self._answered(True, f"— option {picked}.")
        else:
            self._answered(False, f'<span class="bad">✗ Option {html.escape(picked)} is not '
                                  'right</span> — think again, or ask for a hint.')

    def _answered(self, right: bool, feedback: str) -> None:
        with self.lock:
            self.feedback = feedback
        if right:
            self.mark_done()
        self.recheck()

    def _on_hint(self, _event: Any) -> None:
        task = self._task()
        if task is None:
            return
        with self.lock:
            self.hints_shown = min(self.hints_shown + 1, len(task.hints))
            n = self.hints_shown
            path = self.lesson.path if self.lesson is not None else ""
        items = "".join(f'<li data-lesson-hint="{i + 1}">{render_inline(path, h)}</li>'
                        for i, h in enumerate(task.hints[:n]))
        self.hints.content = f'<div class="rpr"><strong>Hints</strong><ol>{items}</ol></div>'
        self.hints.visible = True
        self.hint_button.disabled = n >= len(task.hints)

    def _on_solution(self, _event: Any) -> None:
        task = self._task()
        if task is None:
            return
        with self.lock:
            self.solution_shown = True
            path = self.lesson.path if self.lesson is not None else ""
        if task.kind == "number":
            what = f"<p>The answer at the step's set-up: <strong>{task.solution:.6g}</strong></p>"
        elif task.kind == "choice":
            what = f"<p>The right option: <strong>{task.solution}</strong></p>"
        else:
            what = "<p>“Apply solution” puts the app in a state that passes the check.</p>"
        explain = render(path, task.explain) if task.explain else ""
        self.solution.content = (f'<div class="rpr box" data-lesson-solution="1">'
                                 f'<strong>Worked solution</strong>{what}{explain}</div>')
        self.solution.visible = True
        self.apply_button.visible = task.kind == "condition"

    def _on_apply(self, _event: Any) -> None:
        from lessons import solution_scene

        with self.lock:
            lesson, k = self.lesson, self.index
            if lesson is None or lesson.steps[k].task is None:
                return
            self.applying += 1
        try:
            self._apply(solution_scene(lesson, k))
        finally:
            self._applied()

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
            if not self.can_save:
                return
            data = self.progress.to_json()
        try:
            self.session.client.local_storage.set_item(STORAGE_KEY, data)
        except Exception as e:  # a closing tab; progress is best effort
            print(f"[rpr-lab] lessons: could not save progress: {e!r}", file=sys.stderr)

    def restore(self, wanted: str | None, stored: Any = _UNREAD) -> None:
        """Read saved progress from the browser, then open ``wanted`` or the saved lesson.

        ``stored`` is the saved JSON if the caller has read it already (``_UNREAD`` if not).
        If the browser cannot be read, nothing is saved from this tab either: saving would
        overwrite progress that is still there.
        """
        from lessons import find_lesson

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
    session.lessons_panel = panel  # type: ignore[attr-defined]
    threading.Thread(target=panel.restore, args=(wanted, stored), name="lessons-restore",
                     daemon=True).start()
