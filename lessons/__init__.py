"""Self-guided lessons on Problem 7.9: lesson files, their checks and the live quantities.

A lesson is a Markdown file ``lessons/NN-name.md`` (format: ``lessons/README.md``). This package is
pure Python over ``rpr_core``; the app's Lessons panel (``app/panels/lessons.py``) shows lessons.
Validate lessons with ``python -m lessons check [files...]``.
"""

from lessons.check import (
    CheckReport,
    Scene,
    check_files,
    check_lesson,
    scene_at,
    solution_scene,
    task_scene,
)
from lessons.expr import Expression, ExpressionError, compile_expression
from lessons.lesson import (
    Lesson,
    LessonError,
    Problem,
    Setup,
    Step,
    Task,
    lesson_files,
    load_lesson,
    parse_lesson,
)
from lessons.quantities import NAMES, SIM_NAMES, SimValues, live_quantities

__all__ = [
    "NAMES",
    "SIM_NAMES",
    "CheckReport",
    "Expression",
    "ExpressionError",
    "Lesson",
    "LessonError",
    "Problem",
    "Scene",
    "Setup",
    "SimValues",
    "Step",
    "Task",
    "check_files",
    "check_lesson",
    "compile_expression",
    "find_lesson",
    "lesson_files",
    "live_quantities",
    "load_all",
    "load_lesson",
    "parse_lesson",
    "scene_at",
    "solution_scene",
    "task_scene",
]


def load_all(*, check_math: bool = True) -> list[Lesson]:
    """Every lesson shipped in this package, in order (``LessonError`` if one is broken)."""
    return [load_lesson(p, check_math=check_math) for p in lesson_files()]


def find_lesson(name: str, lessons: list[Lesson] | None = None) -> Lesson:
    """The lesson called ``name``: ``"03-inertia-matrix"``, ``"inertia-matrix"``, ``"3"`` or a
    prefix of the slug; ``ValueError`` listing the lessons if none (or several) match."""
    pool = load_all() if lessons is None else lessons
    key = name.strip().lower().removesuffix(".md")
    exact = [x for x in pool if key in (x.name, x.slug) or (key.isdigit() and int(key) == x.number)]
    if len(exact) == 1:
        return exact[0]
    prefix = [x for x in pool if x.slug.startswith(key) or x.name.startswith(key)]
    if len(prefix) == 1 and not exact:
        return prefix[0]
    known = ", ".join(x.name for x in pool)
    what = "matches several lessons" if (exact or prefix) else "matches no lesson"
    raise ValueError(f"{name!r} {what}; lessons: {known}")
