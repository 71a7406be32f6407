"""Validate lessons: every set-up is a valid app state and every task's solution passes its check.

``check_lesson`` goes beyond parsing: it builds the state each step puts the app in (the set-ups
of steps 1..k merged, on the default arm at rest), checks that the state is valid (parameters,
stroke), and then, per task kind:

- condition (``check:``): the check must be false at the step's state (else the student has
  nothing to do) and true once the solution is applied; if the check reads simulation values, or
  the solution starts a simulation, the checker runs it for ``run`` simulated seconds first;
- number (``answer:``): the worked ``solution`` must match the answer expression evaluated at the
  step's state within the tolerance (the lecturer's hand calculation against the library);
- choice (``options:``): the solution names an existing option and ``verify:``, if given, holds;
- formula (``formula:``): the solution formula equals the quantity at random arms and states
  (``judge_formula``, the same judge the app uses for a student's formula).

``honesty`` finds what makes a lesson undoable or dishonest (a hidden panel named, a solution
only a hidden panel can set, an asked-for quantity on screen before the answer); ``coverage``
says per seed equation whether a task reads it. ``task_scene`` is the frozen state a numeric
answer is judged at (a varied instance drawn from a seed, or the step's own state).
"""

from __future__ import annotations

import math
import random
import re
import zlib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from lessons.arm_names import DEFAULT_ARM, arm_formula_names, arm_live, lesson_arm
from lessons.expr import NUMBER, ExpressionError, compile_expression, explain_error, to_latex
from lessons.lesson import (
    FORMULA_NAMES,
    SEED_EQUATIONS,
    Lesson,
    LessonError,
    Problem,
    Setup,
    Step,
    Task,
    load_lesson,
)
from lessons.quantities import (
    EQUATIONS_OF,
    PANEL_SHOWS,
    SIM_NAMES,
    UNHIDEABLE,
    VIEW_SHOWS,
    SimValues,
    live_quantities,
)
from rpr_core import Arm, RPRParams, energy
from rpr_core.arm import Joint, Link
from rpr_core.lab_state import VIEW_DEFAULTS
from rpr_core.simulation import LiveSimulator
from rpr_core.torque_spec import torque_from_spec

__all__ = ["FORMULA_SAMPLES", "CheckReport", "FormulaVerdict", "Scene", "check_files",
           "check_lesson", "coverage", "instance_seed", "judge_formula", "option_order",
           "scene_at", "solution_scene", "task_scene", "visible_asked"]

FORMULA_SAMPLES = 24  # random arms and states a typed formula is compared at
FORMULA_SEED = 7  # fixed: every student's formula is judged at the same states
PANEL_TITLES = {"state": "State", "params": "Parameters", "euler_lagrange": "Euler-Lagrange",
                "newton_euler": "Newton-Euler", "properties": "Properties",
                "simulation": "Simulation", "export": "Export"}
_SETTABLE_FROM = {"q": "state", "qd": "state", "qdd": "state", "params": "params",
                  "simulate": "simulation"}


@dataclass(frozen=True)
class Scene:
    """The app state a lesson step describes: joint state, arm, view, panels, simulation."""

    q: tuple[float, ...] = (0.0, 0.0, 0.0)
    qd: tuple[float, ...] = (0.0, 0.0, 0.0)
    qdd: tuple[float, ...] = (0.0, 0.0, 0.0)
    params: dict[str, float] = field(default_factory=dict)  # changes from RPRParams()
    view: dict[str, Any] = field(default_factory=dict)
    panels: tuple[str, ...] | None = None
    simulate: dict[str, Any] | None = None  # the torque spec of a simulation that runs
    run: float = 0.0
    arm_name: str = DEFAULT_ARM  # the lesson's arm (a preset name)

    @property
    def seed_arm(self) -> bool:
        """True on the seed's RPR (``arm()`` is then its ``RPRParams``)."""
        return self.arm_name == DEFAULT_ARM

    def dh_arm(self) -> Arm:
        """The lesson's arm as an ``rpr_core.Arm`` (the seed's built from ``arm()``)."""
        return Arm.from_rpr(self.arm()) if self.seed_arm else lesson_arm(self.arm_name)

    def arm(self) -> Any:
        """The ``RPRParams`` (``ValueError`` if the merged parameters are invalid)."""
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
    if lesson.arm != DEFAULT_ARM:
        n = lesson_arm(lesson.arm).n
        scene = Scene(q=(0.0,) * n, qd=(0.0,) * n, qdd=(0.0,) * n, arm_name=lesson.arm)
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


def instance_seed(seed: int, lesson: Lesson, index: int) -> int:
    """The seed of one step's instance for a student (or class) seed: stable across runs."""
    return zlib.crc32(f"{int(seed)}:{lesson.name}:{index}".encode())


def task_scene(lesson: Lesson, index: int, seed: int | None = None) -> Scene:
    """The frozen state step ``index``'s answer is judged at.

    The step's own state; for a task with ``vary`` and a ``seed``, an instance drawn from it
    (values rounded to two decimals, so the student can read them off the panels).
    """
    scene = scene_at(lesson, index)
    task = lesson.steps[index].task
    if seed is None or task is None or not task.vary:
        return scene
    rng = random.Random(instance_seed(seed, lesson, index))
    arm = scene.arm()
    changes: dict[str, Any] = {}
    params = dict(scene.params)
    if "params" in task.vary:
        for k in ("m1", "m2", "m3", "I1z", "I2z", "I3z"):
            params[k] = round(getattr(arm, k) * rng.uniform(0.5, 1.5), 2)
        params["lc3"] = round(arm.lc3 * rng.uniform(0.6, 1.0), 2)
        arm = scene.arm().replace(**params)
        changes["params"] = params
    if "q" in task.vary:
        lo, hi = max(arm.q2_min, -1.0), min(arm.q2_max, 1.0)
        changes["q"] = (round(rng.uniform(-3.0, 3.0), 2),
                        round(lo + (hi - lo) * rng.uniform(0.1, 0.9), 3),
                        round(rng.uniform(-3.0, 3.0), 2))
    for key, span in (("qd", 2.0), ("qdd", 3.0)):
        if key in task.vary:
            changes[key] = tuple(round(rng.uniform(-span, span), 2) for _ in range(3))
    return replace(scene, **changes)


def option_order(task: Task, seed: int | None) -> list[int]:
    """The order (0-based file indices) a choice task's options are shown in for a seed."""
    order = list(range(len(task.options)))
    if task.shuffle and seed is not None:
        random.Random(zlib.crc32(f"{seed}:{task.line}:{task.prompt}".encode())).shuffle(order)
    return order


@dataclass(frozen=True)
class FormulaVerdict:
    """How a typed formula fared: ``ok``; ``message`` for the student; ``latex`` of what they
    typed (empty when it does not parse)."""

    ok: bool
    message: str
    latex: str = ""


def _random_arms(scene: Scene, n: int) -> list[tuple[Any, Any, Any, Any]]:
    """``n`` random arms and states (fixed seed) near the step's arm, in its plane."""
    rng = random.Random(FORMULA_SEED)
    base = scene.arm()
    out: list[Any] = []
    while len(out) < n:
        ch = {k: getattr(base, k) * rng.uniform(0.5, 1.5)
              for k in ("m1", "m2", "m3", "l1", "l3", "I1z", "I2z", "I3z")}
        ch["lc1"] = ch["l1"] * rng.uniform(0.2, 0.8)
        ch["lc3"] = ch["l3"] * rng.uniform(0.2, 0.8)
        ch["g"] = 0.0 if base.g == 0.0 else rng.uniform(5.0, 15.0)
        try:
            arm = base.replace(**ch)
        except ValueError:
            continue
        q = (rng.uniform(-3, 3), rng.uniform(arm.q2_min, arm.q2_max), rng.uniform(-3, 3))
        qd = tuple(rng.uniform(-2, 2) for _ in range(3))
        qdd = tuple(rng.uniform(-3, 3) for _ in range(3))
        out.append((arm, q, qd, qdd))
    return out


def _random_dh_arms(arm: Arm, n: int) -> list[tuple[Any, Any, Any, Any]]:
    """``n`` random variants (fixed seed) of a preset arm and states: masses, link lengths,
    COM offsets, zz inertias and gravity scaled by 0.5 ... 1.5 (the arm's plane kept)."""
    rng = random.Random(FORMULA_SEED)
    out: list[Any] = []
    for _ in range(n):
        joints = tuple(Joint(j.type, j.a * rng.uniform(0.5, 1.5), j.alpha, j.d, j.theta)
                       for j in arm.joints)
        links = []
        for link in arm.links:
            s = rng.uniform(0.5, 1.5)
            inertia: Any = tuple(tuple(x * s for x in row) for row in link.inertia)
            com = (link.com[0] * rng.uniform(0.5, 1.5), *link.com[1:])
            links.append(Link(link.mass * rng.uniform(0.5, 1.5), com, inertia))
        g = rng.uniform(0.5, 1.5)
        variant = arm.replace(joints=joints, links=tuple(links),
                              gravity=tuple(x * g for x in arm.gravity))
        states = [tuple(rng.uniform(-s, s) for _ in range(arm.n)) for s in (3.0, 2.0, 3.0)]
        out.append((variant, *states))
    return out


def _samples(scene: Scene) -> list[tuple[Any, Mapping[str, float]]]:
    """The live quantities at the random arms and states a formula is judged at."""
    if scene.seed_arm:
        return [(arm, live_quantities(q, qd, qdd, arm))
                for arm, q, qd, qdd in _random_arms(scene, FORMULA_SAMPLES)]
    return [(arm, arm_live(arm, q, qd, qdd))
            for arm, q, qd, qdd in _random_dh_arms(scene.dh_arm(), FORMULA_SAMPLES)]


def judge_formula(task: Task, scene: Scene, typed: str) -> FormulaVerdict:
    """Compare a typed formula with the task's quantity at many random arms and states."""
    assert task.formula is not None
    names = FORMULA_NAMES if scene.seed_arm else arm_formula_names(scene.dh_arm())
    try:
        expr = compile_expression(typed, names)
    except ExpressionError as e:
        return FormulaVerdict(False, explain_error(e))
    if expr.kind != NUMBER:
        return FormulaVerdict(False, "a formula is a number, not a condition: leave out "
                                     "< > == and/or")
    latex = to_latex(typed)
    bad = 0
    for _arm, live in _samples(scene):
        try:
            want = float(task.formula.evaluate(live))
            got = float(expr.evaluate(live))
        except ExpressionError:
            bad += 1
            continue
        if not abs(got - want) <= task.tolerance * max(1.0, abs(want)):
            bad += 1
    if bad:
        return FormulaVerdict(False, f"not the same quantity: it differs at {bad} of "
                                     f"{FORMULA_SAMPLES} random arms and states", latex)
    return FormulaVerdict(True, f"equal at all {FORMULA_SAMPLES} random arms and states", latex)


def evaluate_scene(scene: Scene) -> Mapping[str, float]:
    """The live quantities of a scene; runs its simulation for ``scene.run`` seconds.

    Raises ``ValueError`` for an invalid state, ``RuntimeError`` if the simulation fails.
    """
    if not scene.seed_arm:  # lessons on other arms have no simulations (the parser says so)
        return arm_live(scene.dh_arm(), scene.q, scene.qd, scene.qdd)
    params = scene.arm()
    q2 = scene.q[1]
    if not params.q2_min <= q2 <= params.q2_max:
        raise ValueError(f"q2 = {q2:g} m is outside the stroke [{params.q2_min:g}, "
                         f"{params.q2_max:g}] m")
    if scene.simulate is None:
        return live_quantities(scene.q, scene.qd, scene.qdd, params)
    torque = torque_from_spec(scene.simulate, q_start=scene.q, params=params)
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
    # honesty findings: errors with ``strict``, else reported as warnings
    warnings: list[Problem] = field(default_factory=list)
    visible: int = 0  # asked-for quantities visible before an answer is committed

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


def _shown_names(scene: Scene, hidden: frozenset[str]) -> dict[str, str]:
    """What a student sees at a scene: quantity -> where ("the Euler-Lagrange panel")."""
    out: dict[str, str] = {}
    panels = scene.panels if scene.panels is not None else tuple(PANEL_SHOWS)
    for panel in panels:
        for n in PANEL_SHOWS[panel] - (hidden - UNHIDEABLE.get(panel, frozenset())):
            out.setdefault(n, f"the {PANEL_TITLES.get(panel, panel)} panel")
    view = {**VIEW_DEFAULTS, **scene.view}
    for layer, names in VIEW_SHOWS.items():
        if view.get(layer):
            for n in names - hidden:
                out.setdefault(n, f"the 3D view ({layer})")
    return out


def visible_asked(lesson: Lesson) -> list[tuple[int, str, str]]:
    """(step index, quantity, where) for each asked-for quantity a student can read before
    committing an answer (goal: none)."""
    out = []
    for k, step in enumerate(lesson.steps):
        task = step.task
        if task is None or task.kind not in ("number", "formula"):
            continue
        shown = _shown_names(scene_at(lesson, k), frozenset(task.hide))
        out += [(k, n, shown[n]) for n in sorted(task.asked()) if n in shown]
    return out


_PANEL_MENTION = re.compile(r"\b(" + "|".join(re.escape(t) for t in PANEL_TITLES.values())
                            + r")\s+panels?\b")


def honesty(lesson: Lesson) -> list[Problem]:
    """Is each step doable with what it shows, and does it hide what it asks?"""
    out: list[Problem] = []
    titles = {v: k for k, v in PANEL_TITLES.items()}
    for k, step in enumerate(lesson.steps):
        scene = scene_at(lesson, k)
        label = f"step {k + 1} ({step.title})"
        shown = set(scene.panels) | {"lessons"} if scene.panels is not None else None
        task = step.task
        texts = [("text", step.text, step.text_line)]
        if task is not None:
            texts += [("prompt", task.prompt, task.line)] + [("hint", h, task.line)
                                                           for h in task.hints]
        if shown is not None:
            for what, text, line in texts:
                for m in _PANEL_MENTION.finditer(text):
                    if titles[m.group(1)] not in shown:
                        out.append(Problem(lesson.path, line, f"{label}: the {what} names the "
                                           f"{m.group(0)}, which this step hides"))
            if task is not None and task.kind == "condition":
                sol: Setup = task.solution
                keys = [k2 for k2, v in (("q", sol.q), ("qd", sol.qd), ("qdd", sol.qdd),
                                         ("params", sol.params), ("simulate", sol.simulate))
                        if v]
                for key in keys:
                    panel = _SETTABLE_FROM[key]
                    if panel not in shown:
                        out.append(Problem(lesson.path, task.solution_line,
                                           f"{label}: the solution sets {key}, which only the "
                                           f"{PANEL_TITLES[panel]} panel can set, and this "
                                           "step hides it"))
    for k, name, where in visible_asked(lesson):
        step = lesson.steps[k]
        assert step.task is not None
        out.append(Problem(lesson.path, step.task.line,
                           f"step {k + 1} ({step.title}): {name} is asked for but {where} shows "
                           f"it before the answer is committed (add hide: [{name}])"))
    return out


def _task_reads(task: Task | None) -> set[str]:
    """The quantities a task's check, answer or formula reads."""
    read: set[str] = set()
    if task is not None:
        for e in (task.check, task.answer, task.formula):
            if e is not None:
                read |= e.names
    return read


def coverage(lessons: Iterable[Lesson]) -> dict[int, tuple[str, list[str]]]:
    """Per seed equation: ("exercised" | "shown" | "missing", where) from what tasks read and
    what the steps' panels show."""
    exercised: dict[int, list[str]] = {}
    shown: dict[int, list[str]] = {}

    def note(names: Iterable[str], found: dict[int, list[str]], where: str) -> None:
        for n in names:
            for eq in EQUATIONS_OF.get(n, ()):
                found.setdefault(eq, []).append(where)

    for lesson in lessons:
        if lesson.arm != DEFAULT_ARM:  # its names are another arm's, not the seed's equations
            continue
        for k, step in enumerate(lesson.steps):
            where = f"{lesson.number:02d}.{k + 1}"
            note(_task_reads(step.task), exercised, where)
            note(_shown_names(scene_at(lesson, k), frozenset()), shown, where)
    out: dict[int, tuple[str, list[str]]] = {}
    for eq in SEED_EQUATIONS:
        if eq in exercised:
            out[eq] = ("exercised", sorted(set(exercised[eq])))
        elif eq in shown:
            out[eq] = ("shown", sorted(set(shown[eq])))
        else:
            out[eq] = ("missing", [])
    return out


VARY_SAMPLES = 12  # seeds the checker draws a varied task's instance from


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
        _check_condition(task, label, lesson, k, live=live, add=add)
    elif task.kind == "formula":
        _check_formula(task, label, lesson, k, add=add)
    elif _judged_at_the_state(task, label, add) and _verify_holds(task, label, live, add):
        if task.kind == "number":
            _check_number(task, label, lesson, k, live=live, add=add)
        elif not 1 <= task.solution <= len(task.options):
            add(task.solution_line, f"{label}: the solution is option {task.solution}, but "
                                    f"there are {len(task.options)} options")


def _check_condition(task: Task, label: str, lesson: Lesson, k: int, *,
                     live: Mapping[str, float], add: Any) -> None:
    """A check: task is false at the step's state and true once its solution is applied (after
    ``run`` simulated seconds when it reads the simulation)."""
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


def _check_formula(task: Task, label: str, lesson: Lesson, k: int, *, add: Any) -> None:
    """A formula: task's solution equals its quantity (``judge_formula``)."""
    assert task.formula is not None
    if task.formula.names & SIM_NAMES:
        add(task.line, f"{label}: formula {task.formula.text!r} reads simulation values")
        return
    verdict = judge_formula(task, scene_at(lesson, k), task.solution.text)
    if not verdict.ok:
        add(task.solution_line, f"{label}: the solution {task.solution.text!r} is not "
                                f"{task.formula.text}: {verdict.message}")


def _judged_at_the_state(task: Task, label: str, add: Any) -> bool:
    """An answer or a verify reads no simulation value (they are judged at the step's state)."""
    for expr in (task.answer, task.verify):
        if expr is not None and expr.names & SIM_NAMES:
            add(task.line, f"{label}: {expr.text!r} reads simulation values; answers are "
                           "judged at the step's state, use a check: task instead")
            return False
    return True


def _verify_holds(task: Task, label: str, live: Mapping[str, float], add: Any) -> bool:
    """False only if ``verify:`` cannot be evaluated (a false one is a problem, checked on)."""
    if task.verify is None:
        return True
    try:
        ok = task.verify.evaluate(live)
    except ExpressionError as e:
        add(task.line, f"{label}: verify: {e}")
        return False
    if not ok:
        add(task.line, f"{label}: verify {task.verify.text!r} is false at the step's "
                       f"state ({_describe(task.verify.names, live)})")
    return True


def _check_number(task: Task, label: str, lesson: Lesson, k: int, *,
                  live: Mapping[str, float], add: Any) -> None:
    """An answer: task's worked solution matches the answer at the step's state, and every
    varied instance can be answered."""
    assert task.answer is not None
    try:
        expected = task.answer.evaluate(live)
    except ExpressionError as e:
        add(task.line, f"{label}: answer: {e}")
        return
    for seed in range(VARY_SAMPLES) if task.vary else ():
        inst = task_scene(lesson, k, seed)
        try:
            value = task.answer.evaluate(evaluate_scene(replace(inst, run=0.0)))
            if not math.isfinite(value):
                raise ExpressionError("not finite")
        except (ValueError, RuntimeError) as e:
            add(task.line, f"{label}: vary: the instance of seed {seed} cannot be "
                           f"answered: {e}")
            break
    if not task.accepts(task.solution, expected):
        tol = f"{task.tolerance:.3g}" + (" (relative)" if task.rel else "")
        add(task.solution_line, f"{label}: the solution {task.solution:.6g} does not match "
                                f"the answer {task.answer.text} = {expected:.6g} at the "
                                f"step's state (tolerance {tol})")


def check_files(paths: Iterable[str | Path], *, strict: bool = False) -> CheckReport:
    """Parse and check each lesson file; ``strict`` makes the honesty findings errors."""
    report = CheckReport()
    for path in paths:
        try:
            lesson = load_lesson(path)
        except LessonError as e:
            report.problems.extend(e.problems)
            continue
        report.lessons.append(lesson)
        report.problems.extend(check_lesson(lesson))
        found = honesty(lesson)
        report.visible += len(visible_asked(lesson))
        (report.problems if strict else report.warnings).extend(found)
    return report
