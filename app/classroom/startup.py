"""What ``rpr-lab`` prints when it starts, and the lecturer's link file (mode 0600)."""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path
from typing import Any

from app.classroom.hub import hub_for
from app.classroom.lan import join_host, join_url, lecturer_url, qr_terminal

__all__ = ["startup_lines", "write_lecturer_link"]


def _private_dir() -> Path:
    """A directory only this user can read: ``$XDG_RUNTIME_DIR`` (0700 by specification) when it
    is set and ours, else a fresh ``tempfile.mkdtemp`` directory (0700)."""
    runtime = os.environ.get("XDG_RUNTIME_DIR")
    if runtime:
        d = Path(runtime)
        try:
            st = d.lstat()
            getuid = getattr(os, "getuid", None)
            if (stat.S_ISDIR(st.st_mode) and (getuid is None or st.st_uid == getuid())
                    and not st.st_mode & 0o077):
                return d
        except OSError:
            pass
    return Path(tempfile.mkdtemp(prefix="rpr-lab-"))


def write_lecturer_link(server: Any, directory: Path | None = None) -> Path:
    """Write the lecturer's link(s) to a file only this user can read (mode 0600); its path.

    First line: the link for this machine's browser; second line, when students join over the
    network: the same link on the LAN address (for the lecturer's tablet). The file is
    ``rpr-lab-lecturer-PORT.url`` in ``directory`` (default: ``_private_dir()``).
    """
    hub = hub_for(server)
    d = _private_dir() if directory is None else Path(directory)
    path = d / f"rpr-lab-lecturer-{int(server.port)}.url"
    lines = [lecturer_url(server.url, hub.token)]
    lan = join_url(server.config.host, server.port)
    if lan != server.url:
        lines.append(lecturer_url(lan, hub.token))
    flags = os.O_WRONLY | os.O_CREAT | os.O_TRUNC | getattr(os, "O_NOFOLLOW", 0)
    fd = os.open(path, flags, 0o600)
    try:
        if hasattr(os, "fchmod"):
            os.fchmod(fd, 0o600)  # an older file of ours may have had another mode
        os.write(fd, ("\n".join(lines) + "\n").encode("utf-8"))
    finally:
        os.close(fd)
    hub.link_file = path
    return path


def startup_lines(server: Any, *, link_dir: Path | None = None) -> list[str]:
    """What ``rpr-lab`` prints when it starts: the student URL, and how the lecturer signs in.

    On this machine only, the lecturer link is printed. When students can reach the server
    from other machines, a QR code of the students' URL is printed and the lecturer link is NOT
    (a projector may show this terminal): it goes to a file only this user can read
    (``write_lecturer_link``, in ``link_dir``), whose path is printed instead.
    """
    hub = hub_for(server)
    host = server.config.host
    students = join_url(host, server.port)
    local_only = join_host(host).startswith("127.") or host in ("localhost", "::1")
    lines = [f"RPR Dynamics Lab: open {server.url} in a browser (Ctrl-C to stop)"]
    if local_only:
        lines.append(f"  Students:  {students}   (this machine only; "
                     "use --host 0.0.0.0 to let a classroom join)")
        lines.append(f"  Lecturer:  {lecturer_url(server.url, hub.token)}   "
                     "(keep this link to yourself)")
        return lines
    lines.append(f"  Students:  {students}")
    path = write_lecturer_link(server, link_dir)
    lines.append(f"  Lecturer:  your link is in {path} (readable only by you)")
    lines.append(f'             open it on this machine: xdg-open "$(head -n1 {path})"')
    lines.append(qr_terminal(students).rstrip("\n"))
    return lines
