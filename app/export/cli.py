"""``rpr-lab export [--state STATE.json] --out DIR``: lecture-note exports without a browser.

Writes, for the state in ``STATE.json`` (default: the default arm at rest), the arm as a vector
figure (``arm.svg``, ``arm.pdf``, ``arm.png``), D, C, g and τ as LaTeX (``dynamics.tex``), a
simulation of free motion from that state (``simulation.svg/.pdf/.png``, ``simulation.csv``) and
the state it used (``state.json``). The same state gives the same files.

A bad state file (missing, not JSON, unknown fields, non-physical parameters, numbers too large
for a float) is reported on stderr in one line naming the problem, the exit status is 2, and
nothing is written. Files are built in memory
and in a temporary directory beside ``DIR``, and moved into place only when all of them exist.
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import tempfile
from pathlib import Path

from app.export.pack import DEFAULT_DURATION, NOTES, export_files, zip_bytes
from app.style import SIG_DIGITS
from rpr_core.lab_state import LabState

__all__ = ["ExportError", "load_state", "main", "write_files"]

EXIT_BAD_INPUT = 2
EXIT_FAILED = 1


class ExportError(Exception):
    """A problem the user can fix (bad state file, unusable output directory)."""


def load_state(path: str | os.PathLike[str] | None) -> LabState:
    """The ``LabState`` in ``path`` (``None``: the default arm at rest).

    Raises
    ------
    ExportError
        Naming the file and the problem.
    """
    if path is None:
        return LabState()
    p = Path(path)
    try:
        raw = p.read_bytes()
    except FileNotFoundError:
        raise ExportError(f"state file {str(p)!r} not found") from None
    except IsADirectoryError:
        raise ExportError(f"state file {str(p)!r} is a directory, not a file") from None
    except OSError as e:
        raise ExportError(f"state file {str(p)!r} cannot be read: {e.strerror}") from None
    try:
        return LabState.from_json(raw)
    except ValueError as e:
        raise ExportError(f"state file {str(p)!r}: {e}") from None


def write_files(files: dict[str, bytes], out: str | os.PathLike[str]) -> list[Path]:
    """Write ``files`` into directory ``out`` all at once; nothing is left behind on failure.

    The files go to a fresh temporary directory beside ``out`` first. A new ``out`` is that
    directory renamed; into an existing ``out`` the files are moved one by one (existing files
    of the same name are replaced, others are kept).
    """
    target = Path(out)
    if target.exists() and not target.is_dir():
        raise ExportError(f"--out {str(target)!r} exists and is not a directory")
    parent = target.absolute().parent
    if not parent.is_dir():
        raise ExportError(f"--out {str(target)!r}: the directory {str(parent)!r} does not exist")
    try:
        tmp = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".tmp", dir=parent))
    except OSError as e:
        raise ExportError(f"--out {str(target)!r}: cannot write in {str(parent)!r}: "
                          f"{e.strerror}") from None
    try:
        for name, data in files.items():
            (tmp / name).write_bytes(data)
        if target.is_dir():
            for name in files:
                os.replace(tmp / name, target / name)
        else:
            tmp.chmod(0o755)
            os.replace(tmp, target)
    except OSError as e:
        raise ExportError(f"--out {str(target)!r}: {e.strerror or e}") from None
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return [target / name for name in files]


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog="rpr-lab export",
        description="Write figures, LaTeX and the state of the RPR arm for lecture notes.")
    ap.add_argument("--state", metavar="STATE.json",
                    help="a state file saved by the app (default: the default arm at rest)")
    ap.add_argument("--out", metavar="DIR", required=True,
                    help="directory to write into (created if missing)")
    ap.add_argument("--duration", type=float, default=None, metavar="S",
                    help="length of the simulated free motion [s] (default 5)")
    ap.add_argument("--digits", type=int, default=SIG_DIGITS, metavar="N",
                    help=f"significant digits of the numbers in dynamics.tex "
                         f"(default {SIG_DIGITS})")
    ap.add_argument("--dpi", type=float, default=200.0, help="resolution of the PNGs (default 200)")
    ap.add_argument("--no-simulation", action="store_true",
                    help="leave out the simulation plot and CSV")
    ap.add_argument("--zip", action="store_true",
                    help="also write figure-pack.zip holding all the files")
    return ap


def _complain(message: str) -> None:
    """One line on stderr, whatever the message holds (a file's field name may hold a newline)."""
    print("rpr-lab export: " + " ".join(message.splitlines()), file=sys.stderr)


def main(argv: list[str] | None = None) -> int:
    """Run ``rpr-lab export``; returns the exit status (0 ok, 2 bad input, 1 failure)."""
    args = _parser().parse_args(sys.argv[1:] if argv is None else argv)
    duration = DEFAULT_DURATION if args.duration is None else args.duration
    try:
        if not (duration > 0.0 and math.isfinite(duration)):
            raise ExportError(f"--duration must be a positive number of seconds "
                              f"(got {args.duration!r})")
        if not 1 <= args.digits <= 17:
            raise ExportError(f"--digits must be between 1 and 17 (got {args.digits})")
        if not args.dpi > 0:
            raise ExportError(f"--dpi must be > 0 (got {args.dpi})")
        state = load_state(args.state)
        out = Path(args.out)
        if out.exists() and not out.is_dir():
            raise ExportError(f"--out {str(out)!r} exists and is not a directory")
    except ExportError as e:
        _complain(f"error: {e}")
        return EXIT_BAD_INPUT
    try:
        files = export_files(state, duration=duration, digits=args.digits, dpi=args.dpi,
                             simulation=not args.no_simulation)
        if args.zip:
            files["figure-pack.zip"] = zip_bytes(files)
        written = write_files(files, out)
    except ExportError as e:
        _complain(f"error: {e}")
        return EXIT_BAD_INPUT
    except Exception as e:  # a failure while building the files: report it, write nothing
        _complain(f"failed: {type(e).__name__}: {e}")
        return EXIT_FAILED
    for path in written:
        print(path)
    if NOTES in files:  # another arm than the seed's: what could not be drawn, and why
        _complain("note: " + files[NOTES].decode("utf-8").replace("\n", " ").strip())
    return 0
