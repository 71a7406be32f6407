"""``python -m lessons check [files...]`` validates lessons; ``python -m lessons names`` lists the
live quantities a check may read."""

from __future__ import annotations

import argparse
import sys

from lessons.check import check_files, coverage
from lessons.lesson import SEED_EQUATIONS, lesson_files
from lessons.quantities import GROUPS


def _ranges(nums: list[int]) -> str:
    out: list[str] = []
    for n in sorted(nums):
        if out and "-" not in out[-1].split(",")[-1] and int(out[-1]) == n - 1:
            out[-1] = f"{out[-1]}-{n}"
        elif out and "-" in out[-1] and int(out[-1].split("-")[1]) == n - 1:
            out[-1] = f"{out[-1].split('-')[0]}-{n}"
        else:
            out.append(str(n))
    return ", ".join(out) if out else "none"


def coverage_table(lessons: list) -> str:
    """Per seed equation: exercised by a task / shown on a panel / missing, and where
    (lesson.step)."""
    rows = ["eq.  status     where (lesson.step)"]
    for eq, (status, where) in coverage(lessons).items():
        more = f" (+{len(where) - 6})" if len(where) > 6 else ""
        rows.append(f"({eq:>2}) {status:<10} {' '.join(where[:6])}{more}")
    return "\n".join(rows)


def check(files: list[str], *, strict: bool = False, table: bool = True) -> int:
    paths = files or [str(p) for p in lesson_files()]
    if not paths:
        print("no lesson files found", file=sys.stderr)
        return 1
    report = check_files(paths, strict=strict)
    bad_paths = {p.path for p in report.problems}
    for lesson in report.lessons:
        if lesson.path not in bad_paths:
            n_tasks = sum(s.task is not None for s in lesson.steps)
            print(f"ok    {lesson.path}: {lesson.title!r}, {len(lesson.steps)} steps, "
                  f"{n_tasks} tasks, equations {_ranges(list(lesson.equations))}")
    for problem in report.problems:
        print(f"ERROR {problem}")
    for problem in report.warnings:
        print(f"WARN  {problem}")
    if table and report.lessons:
        print("\ncoverage by what the tasks read:\n" + coverage_table(report.lessons))
    cov = coverage(report.lessons)
    counts = {s: sum(1 for v in cov.values() if v[0] == s) for s in ("exercised", "shown",
                                                                    "missing")}
    print(f"\nequations exercised by tasks: {counts['exercised']}, only shown: "
          f"{counts['shown']}, missing: {counts['missing']}; asked-for quantities visible "
          f"before an answer is committed: {report.visible}"
          + ("" if strict else f"; {len(report.warnings)} warning(s) (--strict: errors)"))
    covered = report.equations()
    missing = [n for n in SEED_EQUATIONS if n not in covered]
    print(f"\n{len(paths)} lesson file(s), {len(report.problems)} problem(s); "
          f"seed equations covered: {_ranges(sorted(covered))}"
          + (f"; not covered: {_ranges(missing)}" if missing else " (all of 1-46)")
          + " (as the front matter lists them)")
    if not files and missing:
        print("ERROR the shipped lessons must cover every seed equation (1)-(46)")
        return 1
    unexercised = [eq for eq, (status, _) in cov.items() if status != "exercised"]
    if strict and not files and unexercised:
        print(f"ERROR no task exercises equations {_ranges(unexercised)} (--strict: every "
              "equation (1)-(46) must be read by a task)")
        return 1
    return 1 if report.problems else 0


def names() -> int:
    for group, (members, description) in GROUPS.items():
        print(f"{group}: {description}\n    {' '.join(members)}")
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m lessons", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    p_check = sub.add_parser("check", help="validate lesson files (default: all shipped lessons)")
    p_check.add_argument("files", nargs="*", help="lesson files NN-name.md")
    p_check.add_argument("--strict", action="store_true",
                         help="honesty findings (hidden panels named, asked-for quantities "
                              "visible, solutions needing hidden panels) are errors")
    p_check.add_argument("--no-table", action="store_true", help="omit the coverage table")
    sub.add_parser("names", help="list the live quantities checks may read")
    args = parser.parse_args(argv)
    if args.command == "check":
        return check(args.files, strict=args.strict, table=not args.no_table)
    return names()


if __name__ == "__main__":
    raise SystemExit(main())
