"""Validate lessons: every set-up is a valid app state and every task's solution passes its check.

``check_lesson`` goes beyond parsing: it builds the state each step puts the app in (the set-ups
of steps 1..k merged, on the default arm at rest), checks that the state is valid (parameters,
stroke), and then, per task kind:

- condition (``check:``): the check must be false at the step's state (else the student has
  nothing to do) and true once the solution is applied; if the check reads simulation values, or
  the solution starts a simulation, the checker runs it for ``run`` simulated seconds first;
- number (``answer:``): the worked ``solution`` must match the answer expression evaluated at the
  step's state within the tolerance (the lecturer's hand calculation against the library);
- choice (``options:``): the solution names an existing option and ``verify:``, if given, holds.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from lessons.expr import ExpressionError
from lessons.lesson import Lesson, LessonError, Problem, Setup, Step, Task, load_lesson
from lessons.quantities import SIM_NAMES, SimValues, live_quantities

__all__ = ["CheckReport", "Scene", "check_files", "check_lesson", "scene_at", "solution_scene"]


@dataclass(frozen=True)
class Scene:
    """The app state a lesson step describes: joint state, arm, view, panels, simulation."""

    q: tuple[float, float, float] = (0.0, 0.0, 0.0)
    qd: tuple[float, float, float] = (0.0, 0.0, 0.0)
    qdd: tuple[float, float, float] = (0.0, 0.0, 0.0)
    params: dict[str, float] = field(default_factory=dict)  # changes from RPRParams()
    view: dict[str, Any] = field(default_factory=dict)
    panels: tuple[str, ...] | None = None
    simulate: dict[str, Any] | None = None  # the torque spec of a simulation that runs
    run: float = 0.0

    def arm(self) -> Any:
        """The ``RPRParams`` (``ValueError`` if the merged parameters are invalid)."""
        from rpr_core import RPRParams

        return RPRParams().replace(**self.params)

    def merged(self, s: Setup) -> Scene:
        """This scene changed by a set-up (or solution): only what ``s`` names changes."""
        return replace(self, q=s.q or self.q, qd=s.qd or self.qd, qdd=s.qdd or self.qdd,
                       params={**self.params, **s.params}, view={**self.view, **s.view},
                       panels=s.panels if s.panels is not None else self.panels,
                       simulate=s.simulate, run=s.run)


def scene_at(lesson: Lesson, index: int) -> Scene:
    """The state step ``index`` (0-based) builds: set-ups of steps 0..index merged in order.

    A set-up without ``simulate`` stops a running simulation; a step without a set-up keeps the
    previous one's.
    """
    scene = Scene()
    for step in lesson.steps[:index + 1]:
        if step.setup is not None:
            scene = scene.merged(step.setup)
    return scene


def solution_scene(lesson: Lesson, index: int) -> Scene:
    """The state once the solution of step ``index``'s condition task is applied."""
    scene = scene_at(lesson, index)
    task = lesson.steps[index].task
    if task is None or task.kind != "condition":
        return scene
    sol: Setup = task.solution
    out = scene.merged(sol)
    if sol.simulate is None:  # a solution may keep the step's simulation running
        out = replace(out, simulate=scene.simulate)
    return out


def evaluate_scene(scene: Scene) -> Mapping[str, float]:
    """The live quantities of a scene; runs its simulation for ``scene.run`` seconds.

    Raises ``ValueError`` for an invalid state, ``RuntimeError`` if the simulation fails.
    """
    params = scene.arm()
    q2 = scene.q[1]
    if not params.q2_min <= q2 <= params.q2_max:
        raise ValueError(f"q2 = {q2:g} m is outside the stroke [{params.q2_min:g}, "
                         f"{params.q2_max:g}] m")
    if scene.simulate is None:
        return live_quantities(scene.q, scene.qd, scene.qdd, params)
    from app.torque import torque_from_spec
    from rpr_core import energy

    try:
        from rpr_core.simulation import LiveSimulator
    except ImportError as e:
        raise RuntimeError(f"the simulation engine is not available: {e}") from None

    torque = torque_from_spec(scene.simulate, q_start=scene.q)
    sim = LiveSimulator(list(scene.q), list(scene.qd), params, torque=torque)
    T0, V0 = energy(scene.q, scene.qd, params)
    events: list[Any] = []
    if scene.run > 0:
        # advance in display frames, as the app does, so events are seen the same way
        frames = max(1, round(scene.run * 30))
        for _ in range(frames):
            events += sim.advance(scene.run / frames)
    qdd = sim.qdd
    values = SimValues(t=float(sim.t), work=float(sim.work), E0=float(T0 + V0),
                       lost=float(sum(e.energy_lost for e in events)), events=len(events))
    return live_quantities([float(x) for x in sim.q], [float(x) for x in sim.qd],
                           [float(x) for x in qdd], params, values)


@dataclass
class CheckReport:
    """What ``check_files`` found."""

    lessons: list[Lesson] = field(default_factory=list)
    problems: list[Problem] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    def equations(self) -> set[int]:
        return {n for lesson in self.lessons for n in lesson.equations}


def _describe(names: Iterable[str], live: Mapping[str, float]) -> str:
    parts = []
    for n in sorted(names):
        try:
            parts.append(f"{n} = {live[n]:.6g}")
        except KeyError:
            parts.append(f"{n} unavailable")
    return ", ".join(parts)


def check_lesson(lesson: Lesson) -> list[Problem]:
    """Every problem with a parsed lesson's states and tasks (empty list: all good)."""
    problems: list[Problem] = []

    def add(line: int, message: str) -> None:
        problems.append(Problem(lesson.path, line, message))

    for k, step in enumerate(lesson.steps):
        scene = scene_at(lesson, k)
        where = step.setup.line if step.setup is not None else step.line
        try:
            live = evaluate_scene(replace(scene, run=0.0))
        except (ValueError, RuntimeError) as e:
            add(where, f"step {k + 1} ({step.title}): its state is invalid: {e}")
            continue
        if step.task is not None:
            _check_task(step, k, step.task, lesson, live=live, add=add)
    return problems


def _check_task(step: Step, k: int, task: Task, lesson: Lesson, *, live: Mapping[str, float],
                add: Any) -> None:
    label = f"step {k + 1} ({step.title})"
    if task.kind == "condition":
        assert task.check is not None
        sol: Setup = task.solution
        after = solution_scene(lesson, k)
        reads_sim = bool(task.check.names & SIM_NAMES)
        if reads_sim and after.simulate is None:
            sim_names = ", ".join(sorted(task.check.names & SIM_NAMES))
            add(task.line, f"{label}: the check reads {sim_names}"
                           " but neither the step nor its solution starts a simulation "
                           "(simulate: {source: free})")
            return
        if after.simulate is not None and reads_sim and sol.run <= 0:
            add(task.solution_line, f"{label}: the solution must say how long to simulate "
                                    "before the check is judged (run: seconds)")
            return
        try:
            before = task.check.evaluate(live)
        except ExpressionError:
            before = False  # e.g. needs a simulation value not there yet: not passed
        if before:
            add(task.line, f"{label}: the check {task.check.text!r} already passes at the "
                           f"step's state ({_describe(task.check.names, live)}): the student "
                           "has nothing to do")
        try:
            live_after = evaluate_scene(after)
            passed = task.check.evaluate(live_after)
        except (ValueError, RuntimeError) as e:
            add(task.solution_line, f"{label}: the solution cannot be judged: {e}")
            return
        if not passed:
            add(task.solution_line, f"{label}: the solution does not pass its check "
                                    f"{task.check.text!r}: "
                                    f"{_describe(task.check.names, live_after)}")
        return
    for expr in (task.answer, task.verify):
        if expr is not None and expr.names & SIM_NAMES:
            add(task.line, f"{label}: {expr.text!r} reads simulation values; answers are "
                           "judged at the step's state, use a check: task instead")
            return
    if task.verify is not None:
        try:
            ok = task.verify.evaluate(live)
        except ExpressionError as e:
            add(task.line, f"{label}: verify: {e}")
            return
        if not ok:
            add(task.line, f"{label}: verify {task.verify.text!r} is false at the step's "
                           f"state ({_describe(task.verify.names, live)})")
    if task.kind == "number":
        assert task.answer is not None
        try:
            expected = task.answer.evaluate(live)
        except ExpressionError as e:
            add(task.line, f"{label}: answer: {e}")
            return
        if not task.accepts(task.solution, expected):
            tol = f"{task.tolerance:.3g}" + (" (relative)" if task.rel else "")
            add(task.solution_line, f"{label}: the solution {task.solution:.6g} does not match "
                                    f"the answer {task.answer.text} = {expected:.6g} at the "
                                    f"step's state (tolerance {tol})")
    elif not 1 <= task.solution <= len(task.options):
        add(task.solution_line, f"{label}: the solution is option {task.solution}, but "
                                f"there are {len(task.options)} options")


def check_files(paths: Iterable[str | Path]) -> CheckReport:
    """Parse and check each lesson file."""
    report = CheckReport()
    for path in paths:
        try:
            lesson = load_lesson(path)
        except LessonError as e:
            report.problems.extend(e.problems)
            continue
        report.lessons.append(lesson)
        report.problems.extend(check_lesson(lesson))
    return report
