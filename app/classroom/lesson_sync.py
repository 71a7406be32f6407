"""Lessons in the classroom: a follower's Lessons panel opens the lecturer's step, and the
lecturer's table counts the students on each step and those who solved it.

Talks to a tab's Lessons panel only through its public methods (``app.tab.LessonsLink``): the
panel reads its own fields under its own lock.
"""

from __future__ import annotations

import sys
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

from app.tab import LESSONS

if TYPE_CHECKING:
    from app.tab import LessonsLink, Tab
    from lessons import Lesson

__all__ = ["lesson_counts", "lessons_of", "sync_lesson"]

# Per lesson name, per step (0-based): (students on it, students who solved it, nicknames on it).
Counts = dict[str, dict[int, tuple[int, int, tuple[str, ...]]]]


def lessons_of(session: Tab) -> LessonsLink | None:
    """The tab's Lessons panel, if it has one."""
    return session.registry.get(LESSONS)


def sync_lesson(panel: LessonsLink, want: Lesson | None, index: int) -> None:
    """Open the lecturer's lesson ``want`` at step ``index`` in a follower's Lessons panel (or
    close it for None), unless it shows that already. The follower's own copy of the lesson is
    opened when it has one (its own instance seed)."""
    cur, at = panel.position()
    if (cur is None and want is None) or (
            cur is not None and want is not None and cur.name == want.name and at == index):
        return
    try:
        if want is None:
            panel.close_lesson()
        else:
            mine = next((x for x in panel.lessons if x.name == want.name), want)
            panel.open(mine, index, apply=False)
    except Exception as e:  # a lesson this tab cannot show must not stop the stream
        print(f"[rpr-lab] classroom: lesson sync failed: {e!r}", file=sys.stderr)


def lesson_counts(panels: Iterable[LessonsLink]) -> Counts:
    """The students' Lessons panels counted per lesson and step (``ClassroomHub.lesson_counts``).
    Counts only: a student without a nickname is not named."""
    out: dict[str, dict[int, list[Any]]] = {}
    for panel in panels:
        lesson, index, done, nick = panel.standing()
        for name, steps in done.items():
            for k in steps:
                out.setdefault(name, {}).setdefault(k, [0, 0, []])[1] += 1
        if lesson is not None:
            row = out.setdefault(lesson.name, {}).setdefault(index, [0, 0, []])
            row[0] += 1
            if nick:
                row[2].append(nick)
    return {name: {k: (v[0], v[1], tuple(sorted(v[2]))) for k, v in sorted(steps.items())}
            for name, steps in sorted(out.items())}
