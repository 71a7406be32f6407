"""The ``rpr-lab`` command: ``rpr-lab [options]`` serves the lab, ``rpr-lab export ...`` writes
figures for lecture notes without a browser."""

from __future__ import annotations

import sys

from app.server import main as serve_main


def main(argv: list[str] | None = None) -> None:
    """Entry point of the ``rpr-lab`` console script and of ``python -m app``."""
    args = sys.argv[1:] if argv is None else list(argv)
    if args and args[0] == "export":
        from app.export.cli import main as export_main  # start-up time: only `export` needs it

        raise SystemExit(export_main(args[1:]))
    serve_main(args)
