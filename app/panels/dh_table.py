"""Edit the DH table panel: the arm's joints and links as rows the student can change.

One row per joint (1-4): its type (R or P), the DH parameters a [m], α [deg], d [m] and the
θ offset [deg] (shown in degrees, stored in radians: A_i = Rot_z(θ) Trans_z(d) Trans_x(a)
Rot_x(α), the joint variable added to θ for R, to d for P), a prismatic joint's stroke, and its
link's mass, centre of mass and inertia about the centre of mass, both in DH frame i. "Add
joint" and "Remove last joint" change the draft; "Apply" builds the arm (``rpr_core.Arm``, which
validates every field) and shows it. A refused table shows the message inline, escaped, and the
previous arm stays. The arm's JSON can be downloaded, and an arm loaded from JSON text.
"""

from __future__ import annotations

import html
import json
import math
import threading
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from app.format import parse_number
from app.panels.state import MAX_JOINTS, parse_numbers
from app.snapshot import Snapshot
from rpr_core import Arm
from rpr_core._excerpt import excerpt

if TYPE_CHECKING:
    from app.tab import Tab as Session

__all__ = ["DEFAULT_ROW", "EDITED", "Row", "arm_from_rows", "build", "rows_of"]

EDITED = " (edited)"  # appended to a preset's name once its table is edited


@dataclass(frozen=True)
class Row:
    """One joint and its link as the panel shows them (angles in degrees).

    ``stroke`` is "" (no limits) or "lo, hi" [m]; ``com`` three numbers [m]; ``inertia`` six,
    Ixx, Iyy, Izz, Ixy, Ixz, Iyz [kg·m²], about the COM in frame i.
    """

    type: str = "R"
    a: float = 0.3
    alpha_deg: float = 0.0
    d: float = 0.0
    theta_deg: float = 0.0
    stroke: str = ""
    mass: float = 1.0
    com: str = "-0.15, 0, 0"
    inertia: str = "0, 0.0075, 0.0075, 0, 0, 0"


DEFAULT_ROW = Row()  # the joint "Add joint" appends: a revolute link 0.3 m long, 1 kg


def _nums(values: Any) -> str:
    return ", ".join(f"{float(v):.12g}" for v in values)


def rows_of(arm: Arm) -> list[Row]:
    """The rows of ``arm``'s table (angles in degrees)."""
    rows = []
    for i, (j, link) in enumerate(zip(arm.joints, arm.links)):
        lim = arm.limits[i] if arm.limits else None
        m = link.inertia
        rows.append(Row(type=j.type, a=float(j.a), alpha_deg=math.degrees(j.alpha), d=float(j.d),
                        theta_deg=math.degrees(j.theta), stroke="" if lim is None else _nums(lim),
                        mass=float(link.mass), com=_nums(link.com),
                        inertia=_nums((m[0][0], m[1][1], m[2][2], m[0][1], m[0][2], m[1][2]))))
    return rows


def _parse(where: str, text: str, n: int) -> tuple[float, ...]:
    try:
        return parse_numbers(str(text), n)
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None


def _row_description(i: int, row: Row) -> tuple[dict[str, Any], dict[str, Any], Any]:
    """(joint, link, limits) of row i as the ``rpr_core.Arm`` description has them."""
    joint = {"type": row.type, "a": row.a, "alpha": math.radians(row.alpha_deg), "d": row.d,
             "theta": math.radians(row.theta_deg)}
    com = _parse(f"links[{i}].com", row.com, 3)
    xx, yy, zz, xy, xz, yz = _parse(f"links[{i}].inertia (Ixx, Iyy, Izz, Ixy, Ixz, Iyz)",
                                    row.inertia, 6)
    link = {"mass": row.mass, "com": list(com),
            "inertia": [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]}
    limits = list(_parse(f"limits[{i}] (lo, hi)", row.stroke, 2)) if row.stroke.strip() else None
    return joint, link, limits


def arm_from_rows(rows: list[Row], base: Arm) -> Arm:
    """The arm of ``rows``, with ``base``'s gravity and source, named after it (a preset's name
    gets ``EDITED``). ``ValueError`` naming the field for a refused table."""
    parts = [_row_description(i, row) for i, row in enumerate(rows)]
    name = base.name
    if name in Arm.presets() and Arm.preset(name) == base:
        name += EDITED
    return Arm.from_dh(joints=[p[0] for p in parts], links=[p[1] for p in parts],
                       limits=[p[2] for p in parts], gravity=tuple(base.gravity), name=name,
                       source=base.source)


def _msg(text: str) -> str:
    return (f'<div class="rpr"><div class="msg" data-dh-error="1">{html.escape(text)}; '
            "the previous arm is kept</div></div>")


@dataclass(frozen=True)
class _RowInputs:
    """The inputs of one row (in its own folder, "Joint i")."""

    folder: Any
    type: Any
    a: Any
    alpha_deg: Any
    d: Any
    theta_deg: Any
    stroke: Any
    mass: Any
    com: Any
    inertia: Any

    def read(self, i: int) -> Row:
        """The row as typed; ``ValueError`` naming the field for a value that is no number."""
        def number(where: str, h: Any) -> float:
            v = h.value
            try:
                return float(v) if isinstance(v, (int, float)) else parse_number(str(v))
            except (TypeError, ValueError):
                raise ValueError(f"{where} must be a number (got {excerpt(v)})") from None

        j = f"joints[{i}]"
        return Row(type=str(self.type.value), a=number(f"{j}.a", self.a),
                   alpha_deg=number(f"{j}.alpha", self.alpha_deg), d=number(f"{j}.d", self.d),
                   theta_deg=number(f"{j}.theta", self.theta_deg),
                   stroke=str(self.stroke.value), mass=number(f"links[{i}].mass", self.mass),
                   com=str(self.com.value), inertia=str(self.inertia.value))

    def show(self, row: Row) -> None:
        for name in ("type", "a", "alpha_deg", "d", "theta_deg", "stroke", "mass", "com",
                     "inertia"):
            h, v = getattr(self, name), getattr(row, name)
            if h.value != v:
                h.value = v


def _add_row(gui: Any, i: int, row: Row, visible: bool) -> _RowInputs:
    k = i + 1
    with gui.add_folder(f"Joint {k}", expand_by_default=i == 0, visible=visible) as folder:
        return _RowInputs(
            folder=folder,
            type=gui.add_dropdown(f"Type {k}", ("R", "P"), initial_value=row.type,
                                  hint="R: revolute (q adds to θ); P: prismatic (q adds to d)"),
            a=gui.add_number(f"a{k} [m]", row.a, step=0.01, hint="DH: along x_i"),
            alpha_deg=gui.add_number(f"α{k} [deg]", row.alpha_deg, step=1.0,
                                     hint="DH: about x_i; shown in degrees, stored in radians"),
            d=gui.add_number(f"d{k} [m]", row.d, step=0.01, hint="DH: along z_(i-1)"),
            theta_deg=gui.add_number(f"θ{k} offset [deg]", row.theta_deg, step=1.0,
                                     hint="DH: about z_(i-1), added to q for R; degrees"),
            stroke=gui.add_text(f"Stroke {k} [m]", row.stroke,
                                hint="prismatic joints only: lo, hi (empty: no end stops)"),
            mass=gui.add_number(f"Mass {k} [kg]", row.mass, step=0.1, hint="> 0"),
            com=gui.add_text(f"COM {k} [m]", row.com,
                             hint="x, y, z of the centre of mass in frame i"),
            inertia=gui.add_text(f"Inertia {k} [kg·m²]", row.inertia,
                                 hint="Ixx, Iyy, Izz, Ixy, Ixz, Iyz about the COM, in frame i"),
        )


class _DHTablePanel:
    """The draft table (the inputs), its row count, and the arm it was last filled from."""

    def __init__(self, session: Session, rows: list[_RowInputs], msg: Any, json_text: Any,
                 count: Any) -> None:
        self.session = session
        self.rows = rows
        self.msg = msg
        self.json_text = json_text
        self.count_html = count
        self.lock = threading.Lock()  # the draft's row count and the arm shown
        arm = session.state.arm
        self.count = arm.n
        self.shown = arm

    def set_count(self, count: int, *, fill: bool = True) -> None:
        """Show ``count`` rows; with ``fill``, a row shown anew starts as ``DEFAULT_ROW``."""
        with self.lock:
            old, self.count = self.count, count
        for i, r in enumerate(self.rows):
            if fill and old <= i < count:
                r.show(DEFAULT_ROW)
            r.folder.visible = i < count
        self.count_html.content = _count_html(count)

    def add_joint(self) -> None:
        with self.lock:
            count = self.count
        if count < MAX_JOINTS:
            self.set_count(count + 1)
            self.msg.content = ""
        else:
            self.msg.content = _msg(f"an arm has at most {MAX_JOINTS} joints")

    def remove_joint(self) -> None:
        with self.lock:
            count = self.count
        if count > 1:
            self.set_count(count - 1)
            self.msg.content = ""
        else:
            self.msg.content = _msg("an arm has at least 1 joint")

    def apply(self) -> None:
        """Build the arm of the draft and show it (the same arm keeps its state), or say why
        not."""
        with self.lock:
            count = self.count
        try:
            base = self.session.state.arm
            arm = arm_from_rows([r.read(i) for i, r in enumerate(self.rows[:count])], base)
            if arm.replace(name=base.name).to_dict() == base.to_dict():  # nothing changed
                self.msg.content = ""
                return
            self.session.set_arm(arm, keep_state=True)
        except ValueError as e:
            self.msg.content = _msg(str(e))
            return
        self.msg.content = ""

    def load_json(self) -> None:
        text = str(self.json_text.value)
        try:
            try:
                data = json.loads(text)
            except RecursionError:
                raise ValueError("the JSON is nested too deeply") from None
            except ValueError as e:
                raise ValueError(f"not valid JSON: {e}") from None
            self.session.set_arm(Arm.from_dict(data))
        except ValueError as e:
            self.msg.content = _msg(f"arm JSON: {e}")
            return
        self.msg.content = ""

    def download(self) -> None:
        arm = self.session.state.arm
        safe = "".join(c if c.isalnum() or c in "-_" else "-" for c in arm.name) or "arm"
        self.session.client.send_file_download(f"{safe}.json", arm.to_json().encode(),
                                               save_immediately=True)

    def render(self, snap: Snapshot, pushed: frozenset[str]) -> None:
        arm = snap.arm
        with self.lock:
            if arm == self.shown and "arm" not in pushed:
                return
            self.shown = arm
        for r, row in zip(self.rows, rows_of(arm)):
            r.show(row)
        self.set_count(arm.n, fill=False)


def _count_html(count: int) -> str:
    return (f'<div class="rpr"><div class="note" data-k="dh_rows" data-v="{count}">{count} '
            f"joint{'s' if count != 1 else ''} in the table; Apply makes it the arm.</div></div>")


_CONVENTION = ('<div class="rpr"><div class="note">Standard DH: A<sub>i</sub> = Rot<sub>z</sub>(θ) '
               "Trans<sub>z</sub>(d) Trans<sub>x</sub>(a) Rot<sub>x</sub>(α); q<sub>i</sub> adds "
               "to θ (R) or to d (P). Angles in degrees here, radians in the arm's JSON. COM "
               "and inertia (about the COM) in frame i, at the far end of link i.</div></div>")


def build(session: Session) -> None:
    gui = session.client.gui
    arm = session.state.arm
    shown = rows_of(arm)
    with gui.add_folder("Edit the DH table", expand_by_default=False) as folder:
        gui.add_html(_CONVENTION)
        count = gui.add_html(_count_html(arm.n))
        rows = [_add_row(gui, i, shown[i] if i < arm.n else DEFAULT_ROW, i < arm.n)
                for i in range(MAX_JOINTS)]
        edit = gui.add_button_group("Joints", ("Add joint", "Remove last joint"))
        apply = gui.add_button("Apply", hint="build the arm of this table and show it")
        msg = gui.add_html("")
        with gui.add_folder("Arm JSON", expand_by_default=False):
            download = gui.add_button("Download arm JSON")
            json_text = gui.add_text("Arm JSON text", "", hint="paste an arm's JSON, then Load")
            load = gui.add_button("Load arm JSON")
    session.register_panel("dh_table", folder)
    panel = _DHTablePanel(session, rows, msg, json_text, count)
    edit.on_click(lambda _: panel.add_joint() if edit.value == "Add joint"
                  else panel.remove_joint())
    apply.on_click(lambda _: panel.apply())
    download.on_click(lambda _: panel.download())
    load.on_click(lambda _: panel.load_json())
    session.on_render(panel.render)
