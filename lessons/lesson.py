"""Lesson files: parse ``NN-name.md`` into a ``Lesson`` of steps, set-ups and tasks.

The format is documented for authors in ``lessons/README.md``. In short::

    ---
    title: The inertia matrix D(q)
    goals:
      - read d_ij off the arm
    equations: [3-10]
    ---
    ## Step: d12 depends on q3 only

    Text with math, $d_{12} = -l_{c3} m_3 \\sin q_3$.

    ```setup
    q: [0.3, 0.1, 1.0]
    ```

    ```task
    prompt: Make $d_{12}$ vanish.
    check: abs(d12) < 1e-3
    hint: Which joint appears in eq. (6)?
    solution: {q: [0.3, 0.1, 0]}
    ```

Parsing collects every problem it finds (``Problem``: file, line, message) rather than stopping at
the first; ``parse_lesson`` raises ``LessonError`` holding them all.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from lessons.arm_names import DEFAULT_ARM, arm_formula_names, arm_names, lesson_arm
from lessons.expr import CONDITION, NUMBER, Expression, ExpressionError, compile_expression
from lessons.quantities import INPUT_NAMES, NAMES
from lessons.render import MathError, math_fragments, to_mathml
from lessons.values import Entry, ValueSyntaxError, as_number, parse_block
from rpr_core import Arm, RPRParams
from rpr_core._excerpt import excerpt
from rpr_core._validate import vec3
from rpr_core.lab_state import VIEW_DEFAULTS
from rpr_core.torque_spec import validate_spec

__all__ = ["FORMULA_NAMES", "LESSON_FILE", "PANELS", "SEED_EQUATIONS", "Lesson", "LessonError",
           "Problem", "Setup", "Step", "Task", "lesson_files", "parse_lesson", "load_lesson"]

LESSON_FILE = re.compile(r"^(\d{2})-([a-z0-9][a-z0-9-]*)\.md$")
SEED_EQUATIONS = range(1, 47)  # the seed numbers its equations (1)-(46)
PANELS = ("state", "params", "dh_table", "euler_lagrange", "newton_euler", "properties",
          "simulation", "lessons", "export")
PLANES = {"vertical": 9.81, "horizontal": 0.0}

FRONT_KEYS = {"title", "goals", "equations", "summary", "arm"}
SETUP_KEYS = {"q", "qd", "qdd", "params", "plane", "view", "panels", "simulate"}
SOLUTION_KEYS = {"q", "qd", "qdd", "params", "plane", "simulate", "run"}
TASK_KEYS = {"prompt", "check", "answer", "formula", "tolerance", "options", "verify", "solution",
             "hint", "explain", "hide", "vary", "feedback", "shuffle"}
KINDS = ("check", "answer", "formula", "options")  # the key that sets a task's kind
VARY_KEYS = ("q", "qd", "qdd", "params")  # what a varied instance draws from the student's seed
# What a student's formula may read: the joint state and the arm's parameters.
FORMULA_NAMES = tuple(sorted(INPUT_NAMES - {"q2_min", "q2_max"}))
MAX_RUN = 30.0  # [s] of simulated time a solution may ask the checker to run


@dataclass(frozen=True)
class Problem:
    """One thing wrong with a lesson file."""

    path: str
    line: int
    message: str

    def __str__(self) -> str:
        return f"{self.path}:{self.line}: {self.message}"


class LessonError(ValueError):
    """A lesson that does not parse; ``problems`` lists everything found."""

    def __init__(self, problems: list[Problem]) -> None:
        self.problems = problems
        super().__init__("\n".join(str(p) for p in problems))


@dataclass(frozen=True)
class Setup:
    """What a ``setup`` block (or a condition task's solution) changes in the app.

    Only what is given changes: ``None`` / empty means "keep". ``params`` holds the parameter
    fields named (``plane`` is folded into ``params["g"]``).
    """

    line: int
    q: tuple[float, ...] | None = None  # n entries for the lesson's arm
    qd: tuple[float, ...] | None = None
    qdd: tuple[float, ...] | None = None
    params: dict[str, float] = field(default_factory=dict)
    view: dict[str, Any] = field(default_factory=dict)
    panels: tuple[str, ...] | None = None
    simulate: dict[str, Any] | None = None
    run: float = 0.0  # solutions only: simulated seconds before the check is judged


@dataclass(frozen=True)
class Task:
    """A step's task: ``kind`` is ``"condition"``, ``"number"``, ``"formula"`` or ``"choice"``.

    ``solution`` is a ``Setup`` (condition), a float (number), an ``Expression`` over
    :data:`FORMULA_NAMES` (formula) or a 1-based option index (choice). ``hide`` names the live
    quantities the app hides until an answer is committed (predict, then see); ``vary`` what a
    numeric task draws from the student's seed; ``feedback`` one text per option.
    """

    line: int
    kind: str
    prompt: str
    hints: tuple[str, ...]
    solution: Any
    explain: str = ""
    check: Expression | None = None  # condition
    answer: Expression | None = None  # number
    tolerance: float = 0.0  # number: absolute, or relative when rel is True
    rel: bool = False
    options: tuple[str, ...] = ()  # choice
    verify: Expression | None = None  # choice/number: must hold at the step's state
    solution_line: int = 0
    formula: Expression | None = None  # formula: the quantity the student's expression must be
    hide: tuple[str, ...] = ()  # hidden until an answer is committed
    vary: tuple[str, ...] = ()  # number: drawn per student (q, qd, qdd, params)
    feedback: tuple[str, ...] = ()  # choice: one text per option ("" for none)
    shuffle: bool = True  # choice: options in an order drawn from the student's seed

    def names(self) -> frozenset[str]:
        """Every live quantity the task reads."""
        out: set[str] = set()
        for e in (self.check, self.answer, self.verify, self.formula):
            if e is not None:
                out |= e.names
        return frozenset(out)

    def asked(self) -> frozenset[str]:
        """The quantities the student is asked to find (not the inputs q, q̇, q̈, parameters)."""
        e = self.answer if self.kind == "number" else self.formula
        return frozenset() if e is None else e.names - INPUT_NAMES

    def accepts(self, value: float, expected: float) -> bool:
        """True if a numeric answer ``value`` is within tolerance of ``expected``."""
        tol = self.tolerance * abs(expected) if self.rel else self.tolerance
        return math.isfinite(value) and abs(value - expected) <= tol


@dataclass(frozen=True)
class Step:
    title: str
    line: int
    text: str
    text_line: int
    setup: Setup | None = None
    task: Task | None = None


@dataclass(frozen=True)
class Lesson:
    """A parsed lesson file."""

    path: str
    number: int
    slug: str  # file name without number and extension: "inertia-matrix"
    title: str
    goals: tuple[str, ...]
    equations: tuple[int, ...]
    summary: str
    intro: str
    steps: tuple[Step, ...]
    arm: str = DEFAULT_ARM  # the preset the lesson is on (front matter ``arm:``)

    @property
    def name(self) -> str:
        """The file's stem, e.g. ``"03-inertia-matrix"`` (what ``--lesson`` takes)."""
        return f"{self.number:02d}-{self.slug}"


def lesson_files(directory: str | Path | None = None) -> list[Path]:
    """The lesson files ``NN-name.md`` of ``directory`` (default: this package), sorted.

    Other files (``README.md``) are not lessons.
    """
    d = Path(directory) if directory is not None else Path(__file__).parent
    return sorted(p for p in d.iterdir() if p.is_file() and LESSON_FILE.match(p.name))


def load_lesson(path: str | Path, *, check_math: bool = True) -> Lesson:
    """Read and parse one lesson file; ``LessonError`` lists its problems.

    ``check_math=False`` skips converting every LaTeX fragment (the slow part of parsing): the
    app renders steps on demand and the checker validates the math.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise LessonError([Problem(str(p), 0, f"cannot read the file: {e}")]) from None
    return parse_lesson(text, str(p), check_math=check_math)


def parse_lesson(text: str, path: str = "<lesson>", *, check_math: bool = True) -> Lesson:
    """Parse the text of a lesson file; ``LessonError`` lists every problem found."""
    return _Parser(text, path, check_math).parse()


_FENCE = re.compile(r"^```\s*([A-Za-z]*)\s*$")
_STEP = re.compile(r"^##\s+Step:\s*(.*)$")


class _Parser:
    def __init__(self, text: str, path: str, check_math: bool = True) -> None:
        self.lines = text.splitlines()
        self.path = path
        self.with_math = check_math
        self.problems: list[Problem] = []
        self.arm_name = DEFAULT_ARM
        self.arm: Arm | None = None  # None: the seed's RPR (its names, lessons.quantities)

    def problem(self, line: int, message: str) -> None:
        self.problems.append(Problem(self.path, line, message))

    def parse(self) -> Lesson:
        name = Path(self.path).name
        m = LESSON_FILE.match(name)
        number, slug = (int(m.group(1)), m.group(2)) if m else (0, Path(self.path).stem)
        if m is None and self.path != "<lesson>":
            self.problem(0, f"file name {name!r} is not of the form NN-name.md "
                            "(two digits, a dash, lower-case words)")
        front, body_start = self.front_matter()
        intro, steps = self.body(body_start)
        if not steps:
            self.problem(body_start + 1, "a lesson needs at least one '## Step: title'")
        if self.problems:
            raise LessonError(self.problems)
        return Lesson(path=self.path, number=number, slug=slug, title=front["title"],
                      goals=front["goals"], equations=front["equations"],
                      summary=front["summary"], intro=intro, steps=tuple(steps),
                      arm=self.arm_name)

    # --- front matter -------------------------------------------------------------------
    def front_matter(self) -> tuple[dict[str, Any], int]:
        out: dict[str, Any] = {"title": "", "goals": (), "equations": (), "summary": ""}
        if not self.lines or self.lines[0].strip() != "---":
            self.problem(1, "a lesson starts with front matter: a line '---', then title:, "
                            "goals:, equations:, then '---'")
            return out, 0
        try:
            end = next(i for i in range(1, len(self.lines)) if self.lines[i].strip() == "---")
        except StopIteration:
            self.problem(1, "front matter is not closed by a line '---'")
            return out, len(self.lines)
        seen = self.front_entries(self.block(self.lines[1:end], 2))
        if "arm" in seen:
            self.lesson_arm(seen["arm"])
        required = ("title", "goals", "equations") if self.arm is None else ("title", "goals")
        for key in required:
            if key not in seen:
                self.problem(end + 1, f"front matter is missing {key}:")
        if "title" in seen:
            out["title"] = self.title(seen["title"])
        if "summary" in seen:
            out["summary"] = str(seen["summary"].value)
        if "goals" in seen:
            out["goals"] = self.goals(seen["goals"])
        if "equations" in seen:
            out["equations"] = self.equations(seen["equations"])
        return out, end + 1

    def front_entries(self, entries: list[Entry]) -> dict[str, Entry]:
        """The front matter's entries by key (unknown and repeated keys are problems)."""
        seen: dict[str, Entry] = {}
        for e in entries:
            if e.key not in FRONT_KEYS:
                self.unknown(e, FRONT_KEYS, "front matter")
            elif e.key in seen:
                self.problem(e.line, f"{e.key} given twice (first on line {seen[e.key].line})")
            else:
                seen[e.key] = e
        return seen

    def lesson_arm(self, e: Entry) -> None:
        """``arm: <preset name>``: the arm the lesson is on (default the seed's "rpr")."""
        name = e.value
        if not isinstance(name, str) or name not in Arm.presets():
            self.problem(e.line, f"arm: unknown arm {excerpt(name)}; known: "
                                 f"{', '.join(Arm.presets())}")
            return
        self.arm_name = name
        self.arm = None if name == DEFAULT_ARM else lesson_arm(name)

    def names(self) -> frozenset[str]:
        """The names expressions of this lesson may read (its arm's)."""
        return frozenset(NAMES) if self.arm is None else arm_names(self.arm)

    def unknown_name(self, name: str, where: str) -> str:
        """Why ``name`` is refused in ``where`` (a seed-only name on another arm says so)."""
        names = self.names()
        if self.arm is not None and name in NAMES:
            return (f"{where}: {excerpt(name)} is a quantity of the seed's RPR only, not of the "
                    f"arm {self.arm_name!r} (python -m lessons names lists the seed's)")
        close = difflib.get_close_matches(name, sorted(names), n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        return f"{where}: unknown quantity {excerpt(name)}{hint}"

    def title(self, e: Entry) -> str:
        if not isinstance(e.value, str) or not e.value:
            self.problem(e.line, "title must be a line of text")
            return ""
        return e.value

    def goals(self, e: Entry) -> tuple[str, ...]:
        g = e.value
        if isinstance(g, str) and g:
            g = [g]
        if not isinstance(g, list) or not g or not all(isinstance(x, str) and x for x in g):
            self.problem(e.line, "goals must be a list of text items (lines '  - ...')")
            return ()
        for goal in g:
            self.check_math(goal, e.line)
        return tuple(g)

    def equations(self, e: Entry) -> tuple[int, ...]:
        value = e.value
        if not isinstance(value, list) or not value:
            self.problem(e.line, "equations must be a list like [3, 4, 5] or [3-10, 25]")
            return ()
        nums: list[int] = []
        for item in value:
            rng = re.fullmatch(r"\s*(\d+)\s*-\s*(\d+)\s*", item) if isinstance(item, str) else None
            if rng:
                lo, hi = int(rng.group(1)), int(rng.group(2))
                if lo > hi:
                    self.problem(e.line, f"equation range {item!r} runs backwards")
                nums.extend(range(lo, hi + 1))
            elif isinstance(item, float) and item.is_integer():
                nums.append(int(item))
            else:
                self.problem(e.line, f"equations: {item!r} is not an equation number")
        bad = [n for n in nums if n not in SEED_EQUATIONS]
        if bad:
            self.problem(e.line, f"equations: the seed has no equation {bad[0]} "
                                 f"(it numbers {SEED_EQUATIONS[0]}-{SEED_EQUATIONS[-1]})")
        return tuple(sorted(set(nums)))

    # --- body ---------------------------------------------------------------------------
    def body(self, start: int) -> tuple[str, list[Step]]:
        intro: list[str] = []
        steps: list[Step] = []
        cur: dict[str, Any] | None = None
        i = start
        while i < len(self.lines):
            line = self.lines[i]
            n = i + 1
            m = _STEP.match(line)
            if m:
                if cur is not None:
                    steps.append(self.finish_step(cur))
                cur = self.start_step(m.group(1).strip(), n)
                i += 1
                continue
            if line.startswith("## ") or line.startswith("# "):
                self.problem(n, "headings '#'/'## ' are reserved: write '## Step: title' "
                                "to start a step, '###' inside one")
            fence = _FENCE.match(line)
            if fence:
                close = self.fenced_block(fence.group(1), i, cur, intro)
                if close is None:
                    break
                i = close + 1
                continue
            (cur["text"] if cur is not None else intro).append(line)
            i += 1
        if cur is not None:
            steps.append(self.finish_step(cur))
        intro_text = "\n".join(intro).strip()
        self.check_math(intro_text, start + 1)
        return intro_text, steps

    def start_step(self, title: str, n: int) -> dict[str, Any]:
        """A step begun by '## Step: title' on line ``n``: its parts as the body collects them."""
        if not title:
            self.problem(n, "a step needs a title: '## Step: title'")
        return {"title": title, "line": n, "text": [], "text_line": n + 1, "setup": None,
                "task": None}

    def fenced_block(self, kind: str, i: int, cur: dict[str, Any] | None,
                     intro: list[str]) -> int | None:
        """The fenced block opened on line index ``i``: a step's ```setup or ```task, or text
        kept as it is. Returns the index of its closing fence, None if it is not closed."""
        n = i + 1
        close = next((j for j in range(i + 1, len(self.lines))
                      if self.lines[j].strip() == "```"), None)
        if close is None:
            self.problem(n, f"fenced block ```{kind} is not closed by ```")
            return None
        inner = self.lines[i + 1:close]
        if kind not in ("setup", "task"):
            (cur["text"] if cur is not None else intro).extend(self.lines[i:close + 1])
        elif cur is None:
            self.problem(n, f"```{kind} before the first '## Step:'")
        elif cur[kind] is not None:
            self.problem(n, f"a step has at most one ```{kind} block "
                            f"(another on line {cur[kind].line})")
        else:
            cur[kind] = (self.setup(inner, n + 1, n, SETUP_KEYS) if kind == "setup"
                         else self.task(inner, n + 1, n))
        return close

    def finish_step(self, cur: dict[str, Any]) -> Step:
        text = "\n".join(cur["text"]).strip()
        self.check_math(cur["title"], cur["line"])
        self.check_math(text, cur["text_line"])
        if not text and cur["task"] is None:
            self.problem(cur["line"], f"step {cur['title']!r} has neither text nor a task")
        return Step(title=cur["title"], line=cur["line"], text=text,
                    text_line=cur["text_line"], setup=cur["setup"], task=cur["task"])

    def check_math(self, text: str, line: int) -> None:
        if not self.with_math:
            return
        for latex, display in math_fragments(text):
            try:
                to_mathml(latex, display=display)
            except MathError as e:
                self.problem(line, str(e))

    # --- blocks -------------------------------------------------------------------------
    def block(self, lines: list[str], first: int) -> list[Entry]:
        try:
            return parse_block(lines, first)
        except ValueSyntaxError as e:
            self.problem(e.line, e.message)
            return []

    def unknown(self, e: Entry, known: Iterable[str], where: str) -> None:
        close = difflib.get_close_matches(e.key, sorted(known), n=1)
        hint = f" (did you mean {close[0]}?)" if close else ""
        self.problem(e.line, f"unknown key {e.key!r} in {where}{hint}; "
                             f"known: {', '.join(sorted(known))}")

    def vec3(self, e: Entry, what: str) -> tuple[float, ...] | None:
        v = e.value
        if self.arm is not None:
            return self.vector(e, what, self.arm.n)
        if not isinstance(v, list) or len(v) != 3:
            self.problem(e.line, f"{what} must be a list of 3 numbers, like [0, 0.1, 0]")
            return None
        try:  # each entry may be a constant expression (pi/2); the three, one 3-vector check
            return vec3(what, [as_number(x) for x in v])
        except ValueError as err:
            self.problem(e.line, f"{what}: {err}")
            return None

    def vector(self, e: Entry, what: str, n: int) -> tuple[float, ...] | None:
        """A joint vector of the lesson's arm: ``n`` finite numbers."""
        v = e.value
        try:
            if not isinstance(v, list) or len(v) != n:
                raise ValueError(f"must be a list of {n} numbers, one per joint")
            out = tuple(as_number(x) for x in v)
            if not all(math.isfinite(x) for x in out):
                raise ValueError("must be finite")
        except ValueError as err:
            self.problem(e.line, f"{what}: {err}")
            return None
        return out

    def setup(self, lines: list[str], first: int, fence_line: int, keys: set[str]) -> Setup:
        return self.setup_from(self.block(lines, first), fence_line, keys, "```setup")

    def setup_from(self, entries: list[Entry], line: int, keys: set[str], where: str) -> Setup:
        kw: dict[str, Any] = {}
        params: dict[str, float] = {}
        plane: Entry | None = None
        seen: set[str] = set()
        for e in entries:
            if e.key not in keys:
                self.unknown(e, keys, where)
                continue
            if e.key in seen:
                self.problem(e.line, f"{e.key} given twice in {where}")
                continue
            seen.add(e.key)
            if self.arm is not None and e.key in ("params", "plane", "simulate"):
                self.problem(e.line, f"{e.key}: applies to the seed's RPR only (this lesson is "
                                     f"on the arm {self.arm_name!r})")
            elif e.key == "params":
                params.update(self.params(e))
            elif e.key == "plane":
                plane = self.plane(e)
            elif e.key == "run":
                run = self.run(e)
                if run is not None:
                    kw["run"] = run
            else:
                kw[e.key] = self.setup_value(e)
        if plane is not None:
            self.fold_plane(plane, params)
        return Setup(line=line, params=params, **kw)

    def setup_value(self, e: Entry) -> Any:
        """The value of a set-up's q, qd, qdd, view, panels or simulate."""
        if e.key in ("q", "qd", "qdd"):
            return self.vec3(e, e.key)
        read = {"view": self.view, "panels": self.panels, "simulate": self.torque_spec}[e.key]
        return read(e)

    def plane(self, e: Entry) -> Entry | None:
        if e.value not in PLANES:
            self.problem(e.line, f"plane must be vertical or horizontal (got {e.value!r})")
            return None
        return e

    def fold_plane(self, plane: Entry, params: dict[str, float]) -> None:
        """``plane`` sets g unless params gives it, and must not contradict it."""
        g = PLANES[plane.value]
        if "g" in params and (params["g"] == 0.0) != (g == 0.0):
            self.problem(plane.line, f"plane: {plane.value} contradicts params g = "
                                     f"{params['g']}")
        params.setdefault("g", g)

    def run(self, e: Entry) -> float | None:
        """A solution's simulated seconds before the check is judged."""
        try:
            run = as_number(e.value)
            if not 0 < run <= MAX_RUN:
                raise ValueError(f"run must be in (0, {MAX_RUN:g}] seconds (got {run})")
        except ValueError as err:
            self.problem(e.line, str(err))
            return None
        return run

    def params(self, e: Entry) -> dict[str, float]:
        if not isinstance(e.value, dict):
            self.problem(e.line, "params must be a mapping like {g: 0, m3: 2}")
            return {}
        out = {}
        fields = RPRParams.field_names()
        for k, v in e.value.items():
            if k not in fields:
                close = difflib.get_close_matches(k, fields, n=1)
                hint = f" (did you mean {close[0]}?)" if close else ""
                self.problem(e.line, f"unknown parameter {k!r}{hint}; known: {', '.join(fields)}")
                continue
            try:
                out[k] = as_number(v)
            except ValueError as err:
                self.problem(e.line, f"params.{k}: {err}")
        return out

    def view(self, e: Entry) -> dict[str, Any]:
        if not isinstance(e.value, dict):
            self.problem(e.line, "view must be a mapping like {show_forces: true}")
            return {}
        out = {}
        for k, v in e.value.items():
            if k not in VIEW_DEFAULTS:
                self.problem(e.line, f"unknown view option {k!r}; known: "
                                     f"{', '.join(VIEW_DEFAULTS)}")
            elif type(v) is not type(VIEW_DEFAULTS[k]):
                self.problem(e.line, f"view option {k} must be a "
                                     f"{type(VIEW_DEFAULTS[k]).__name__} (got {v!r})")
            else:
                out[k] = v
        return out

    def panels(self, e: Entry) -> tuple[str, ...] | None:
        v = e.value
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
            self.problem(e.line, f"panels must be a list of names from {', '.join(PANELS)}")
            return None
        bad = [x for x in v if x not in PANELS]
        if bad:
            self.problem(e.line, f"unknown panel {bad[0]!r}; known: {', '.join(PANELS)}")
            return None
        return tuple(v)

    def torque_spec(self, e: Entry) -> dict[str, Any] | None:
        def numbers(x: Any) -> Any:
            if isinstance(x, dict):
                return {k: (v if k in ("source", "kind") else numbers(v)) for k, v in x.items()}
            if isinstance(x, list):
                return [numbers(v) for v in x]
            if isinstance(x, str):
                try:
                    return as_number(x)
                except ValueError:
                    return x
            return x

        try:
            return validate_spec(numbers(e.value))
        except ValueError as err:
            self.problem(e.line, f"simulate: {err}")
            return None

    # --- tasks --------------------------------------------------------------------------
    def expression(self, e: Entry, kind: str) -> Expression | None:
        if not isinstance(e.value, str):
            self.problem(e.line, f"{e.key} must be an expression on one line")
            return None
        try:
            expr = compile_expression(e.value, self.names() | frozenset(NAMES))
        except ExpressionError as err:
            self.problem(e.line, f"{e.key}: {err} in {e.value!r}")
            return None
        foreign = sorted(expr.names - self.names())
        if foreign:
            self.problem(e.line, self.unknown_name(foreign[0], e.key))
            return None
        if expr.kind != kind:
            want = ("a condition (true/false), e.g. abs(d12) < 1e-3" if kind == CONDITION
                    else "a number, e.g. d22")
            self.problem(e.line, f"{e.key} must be {want}; {e.value!r} is a {expr.kind}")
            return None
        return expr

    def task_extras(self, by: dict[str, Entry], kind: str, kw: dict[str, Any]) -> None:
        """The optional task keys hide, vary, feedback and shuffle."""
        if "hide" in by:
            self.put(kw, "hide", self.hide(by["hide"]))
        if "vary" in by:
            self.put(kw, "vary", self.vary(by["vary"], kind))
        if "feedback" in by:
            options = by["options"].value if "options" in by else None
            n = len(options) if isinstance(options, list) else -1
            self.put(kw, "feedback", self.feedback(by["feedback"], kind, n))
        if "shuffle" in by:
            self.put(kw, "shuffle", self.shuffle(by["shuffle"], kind))

    @staticmethod
    def put(kw: dict[str, Any], key: str, value: Any) -> None:
        """Set ``kw[key]`` to a value that parsed (None: it did not, a problem says why)."""
        if value is not None:
            kw[key] = value

    def hide(self, e: Entry) -> tuple[str, ...] | None:
        v = [e.value] if isinstance(e.value, str) else e.value
        if not isinstance(v, list) or not v or not all(isinstance(x, str) for x in v):
            self.problem(e.line, "hide must be a list of live quantities, like [d12, d13]")
            return None
        bad = [x for x in v if x not in self.names()]
        if bad:
            self.problem(e.line, self.unknown_name(bad[0], "hide"))
            return None
        return tuple(v)

    def vary(self, e: Entry, kind: str) -> tuple[str, ...] | None:
        v = [e.value] if isinstance(e.value, str) else e.value
        if kind != "answer":
            self.problem(e.line, "vary: applies to answer: tasks only")
        elif self.arm is not None:
            self.problem(e.line, "vary: applies to lessons on the seed's RPR only")
        elif not isinstance(v, list) or not v or not all(x in VARY_KEYS for x in v):
            self.problem(e.line, f"vary must be a list from {', '.join(VARY_KEYS)}")
        else:
            return tuple(v)
        return None

    def feedback(self, e: Entry, kind: str, n_options: int) -> tuple[str, ...] | None:
        if kind != "options":
            self.problem(e.line, "feedback: applies to options: tasks only")
        elif (not isinstance(e.value, list) or len(e.value) != n_options
                or not all(isinstance(x, str) for x in e.value)):
            self.problem(e.line, "feedback must be a list with one text per option "
                                 "(lines '  - ...')")
        else:
            for x in e.value:
                self.check_math(x, e.line)
            return tuple(e.value)
        return None

    def shuffle(self, e: Entry, kind: str) -> bool | None:
        if kind != "options":
            self.problem(e.line, "shuffle: applies to options: tasks only")
        elif e.value not in (True, False, "true", "false"):
            self.problem(e.line, "shuffle must be true or false")
        else:
            return e.value in (True, "true")
        return None

    def task(self, lines: list[str], first: int, fence_line: int) -> Task | None:
        by, hints = self.task_entries(self.block(lines, first))
        n_before = len(self.problems)
        kinds = [k for k in KINDS if k in by]
        if len(kinds) != 1:
            self.problem(fence_line, "a task has exactly one of check: (a live condition), "
                                     "answer: (a numeric question), formula: (an expression to "
                                     "type) or options: (multiple choice)"
                                     + (f"; found {', '.join(kinds)}" if kinds else ""))
            return None
        self.task_requirements(by, hints, fence_line)
        explain = by["explain"].value if "explain" in by else ""
        if explain:
            self.check_math(str(explain), by["explain"].line)
        kw: dict[str, Any] = {}
        kind = kinds[0]
        self.task_extras(by, kind, kw)
        {"formula": self.formula_task, "check": self.check_task, "answer": self.answer_task,
         "options": self.choice_task}[kind](by, kw)
        if "verify" in by and kind != "check":
            kw["verify"] = self.expression(by["verify"], CONDITION)
        if len(self.problems) > n_before or None in (kw.get("check", 0), kw.get("answer", 0),
                                                     kw.get("verify", 0), kw.get("formula", 0)):
            return None
        return Task(line=fence_line, prompt=by["prompt"].value, hints=tuple(hints),
                    explain=str(explain),
                    solution_line=by["solution"].line, **kw)

    def task_entries(self, entries: list[Entry]) -> tuple[dict[str, Entry], list[str]]:
        """A task's entries by key, and its hints (the one key that may repeat)."""
        by: dict[str, Entry] = {}
        hints: list[str] = []
        for e in entries:
            if e.key not in TASK_KEYS:
                self.unknown(e, TASK_KEYS, "```task")
            elif e.key == "hint":
                if not isinstance(e.value, str) or not e.value:
                    self.problem(e.line, "hint must be text")
                else:
                    hints.append(e.value)
                    self.check_math(e.value, e.line)
            elif e.key in by:
                self.problem(e.line, f"{e.key} given twice in ```task")
            else:
                by[e.key] = e
        return by, hints

    def task_requirements(self, by: dict[str, Entry], hints: list[str], fence_line: int) -> None:
        """What every task needs: a prompt, a hint and a solution."""
        if "prompt" not in by or not isinstance(by["prompt"].value, str) or not by["prompt"].value:
            self.problem(fence_line, "a task needs prompt: (what the student should do or answer)")
        else:
            self.check_math(by["prompt"].value, by["prompt"].line)
        if not hints:
            self.problem(fence_line, "a task needs at least one hint:")
        if "solution" not in by:
            self.problem(fence_line, "a task needs solution: (a set-up for check:, the number "
                                     "for answer:, the expression for formula:, the option "
                                     "number for options:)")

    def not_applicable(self, by: dict[str, Entry], keys: tuple[str, ...], task: str) -> None:
        for k in keys:
            if k in by:
                self.problem(by[k].line, f"{k}: does not apply to {task}")

    def formula_task(self, by: dict[str, Entry], kw: dict[str, Any]) -> None:
        """formula: the student types an expression over the state and the parameters."""
        kw["kind"] = "formula"
        kw["formula"] = self.expression(by["formula"], NUMBER)
        kw["tolerance"], kw["rel"] = 1e-6, True
        self.not_applicable(by, ("options", "verify", "tolerance"), "a formula: task")
        if "solution" in by:
            s = by["solution"]
            try:
                sol = compile_expression(str(s.value), FORMULA_NAMES if self.arm is None
                                         else arm_formula_names(self.arm))
                if sol.kind != NUMBER:
                    raise ExpressionError("the solution of a formula: task is a number "
                                          "expression")
                kw["solution"] = sol
            except ExpressionError as err:
                self.problem(s.line, f"solution: {err} (a formula over q1..qdd3 and the "
                                     "parameters)")

    def check_task(self, by: dict[str, Entry], kw: dict[str, Any]) -> None:
        """check: the student brings the live app to a state where the condition holds."""
        kw["kind"] = "condition"
        kw["check"] = self.expression(by["check"], CONDITION)
        self.not_applicable(by, ("tolerance", "options", "verify"), "a check: task")
        if "solution" in by:
            s = by["solution"]
            if not isinstance(s.value, dict):
                self.problem(s.line, "the solution of a check: task is a set-up mapping, "
                                     "like {q: [0, 0.1, 0]} or {simulate: {source: free}, "
                                     "run: 2}")
            else:
                entries = [Entry(k, v, s.line) for k, v in s.value.items()]
                kw["solution"] = self.setup_from(entries, s.line, SOLUTION_KEYS, "solution")

    def answer_task(self, by: dict[str, Entry], kw: dict[str, Any]) -> None:
        """answer: the student types a number, judged within a tolerance."""
        kw["kind"] = "number"
        kw["answer"] = self.expression(by["answer"], NUMBER)
        kw["tolerance"], kw["rel"] = 0.01, True
        if "tolerance" in by:
            self.tolerance(by["tolerance"], kw)
        self.not_applicable(by, ("options",), "an answer: task")
        if "solution" in by:
            try:
                kw["solution"] = as_number(by["solution"].value)
            except ValueError as err:
                self.problem(by["solution"].line, f"solution: {err}")

    def tolerance(self, t: Entry, kw: dict[str, Any]) -> None:
        """An answer's tolerance: absolute (0.01) or relative (2%)."""
        text = str(t.value).strip()
        try:
            if text.endswith("%"):
                kw["tolerance"], kw["rel"] = as_number(text[:-1]) / 100.0, True
            else:
                kw["tolerance"], kw["rel"] = as_number(t.value), False
            if not kw["tolerance"] > 0:
                raise ValueError("tolerance must be > 0")
        except ValueError as err:
            self.problem(t.line, f"tolerance: {err} (write 0.01 or 2%)")

    def choice_task(self, by: dict[str, Entry], kw: dict[str, Any]) -> None:
        """options: the student picks one of the options."""
        kw["kind"] = "choice"
        o = by["options"]
        if (not isinstance(o.value, list) or len(o.value) < 2
                or not all(isinstance(x, str) and x for x in o.value)):
            self.problem(o.line, "options must be a list of at least two text items "
                                 "(lines '  - ...')")
        else:
            kw["options"] = tuple(o.value)
            for x in o.value:
                self.check_math(x, o.line)
        self.not_applicable(by, ("tolerance",), "options:")
        if "solution" in by:
            try:
                pick = as_number(by["solution"].value)
            except ValueError:
                pick = math.nan
            if not pick.is_integer():
                self.problem(by["solution"].line, "the solution of an options: task is "
                                                  "the number of the right option, 1 ...")
            else:
                kw["solution"] = int(pick)
