"""Figures for lecture notes: the arm at a state, a simulation plot, saved deterministically.

The arm figure is drawn in the plane of motion the way the book draws it (x0 right, y0 up, z0 out
of the page), in metres with equal axes: links in the app's link colours, joints, centres of mass,
the base frame and the DH frames 1-3, the Newton-Euler forces f_i and moments τ_i (seed eqs.
29-43) with the seed's symbols, the gravity arrow, and a legend with the scale of every arrow
layer. Colours are ``app.style``'s so that a figure in the notes matches what students saw.
What is drawn comes from the drawing model of ``app.drawing``, which the 3D view draws too;
this module is its matplotlib back end.

Everything uses matplotlib's object API with the Agg canvas (no pyplot, no global figure
state), imported only when a figure is drawn, so that importing this module costs the app's
start-up nothing; rendering is serialised by a lock because the app calls this from a thread pool.
``figure_bytes`` pins everything that would make two renders of the same figure differ (the SVG
hash salt, creation dates), so the same state gives byte-identical files.

Examples
--------
>>> from rpr_core.lab_state import LabState
>>> svg = figure_bytes(arm_figure(LabState(q=(0.4, 0.1, -0.6))), "svg")
>>> svg.startswith(b"<?xml")
True
"""

from __future__ import annotations

import io
import math
import threading
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from typing import TYPE_CHECKING, Any

import numpy as np

from app.drawing import PRINT_ARCS, ArmDrawing, arm_drawing, print_scales
from app.geometry import is_planar, nice_ceil, view_basis
from app.style import (
    ARM_LINK_COLOR_NAMES,
    ARM_LINK_COLORS,
    LINK_COLOR_NAMES,
    LINK_COLORS,
    SIG_DIGITS,
    VECTOR_COLORS,
    hex_color,
)
from rpr_core.lab_state import LabState
from rpr_core.quantities import quantities_at

if TYPE_CHECKING:  # matplotlib is imported where a figure is drawn: it is slow to import
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = [
    "FORMATS",
    "arm_figure",
    "figure_bytes",
    "figure_drawing",
    "simulation_figure",
]

FORMATS = ("svg", "pdf", "png")
_LOCK = threading.RLock()
# Settings that make the files reproducible and the mathematics look like the book's.
_RC: Any = {  # a dict of rcParams (typed Any: matplotlib types the keys as literals)
    "svg.hashsalt": "rpr-lab-export",  # fixed ids in the SVG instead of random ones
    "svg.fonttype": "path",  # glyphs as paths: the SVG renders the same without the fonts
    "pdf.fonttype": 3,  # matplotlib's default: no font-tool timestamps, reproducible
    "mathtext.fontset": "cm",  # Computer Modern, like the printed problem
    "font.family": "serif",
    "font.serif": ["DejaVu Serif"],
    "font.size": 10,
    "axes.unicode_minus": True,
    "path.simplify": False,
}
_METADATA: dict[str, dict[str, Any]] = {
    "svg": {"Date": None, "Creator": "rpr-lab export"},
    "pdf": {"CreationDate": None, "ModDate": None, "Creator": "rpr-lab export",
            "Producer": "matplotlib"},
    "png": {"Software": "rpr-lab export"},
}

_FORCE = hex_color(VECTOR_COLORS["force"])
_MOMENT = hex_color(VECTOR_COLORS["moment"])
_GRAVITY = hex_color(VECTOR_COLORS["gravity"])
_VELOCITY = hex_color(VECTOR_COLORS["velocity"])
_ACCEL = hex_color(VECTOR_COLORS["acceleration"])
_LINKS = tuple(hex_color(c) for c in LINK_COLORS)
_ARM_LINKS = tuple(hex_color(c) for c in ARM_LINK_COLORS)
_FRAME = "#404040"


@contextmanager
def _rendering() -> Iterator[None]:
    """Serialise figure work and apply the export's matplotlib settings (headless: the Agg
    canvas, never a GUI backend)."""
    import matplotlib

    with _LOCK:
        matplotlib.use("Agg", force=False)
        with matplotlib.rc_context(_RC):
            yield


def _num(x: float, unit: str = "") -> str:
    """A number with the app's significant digits, for figure text (mathtext-safe)."""
    x = 0.0 if abs(x) < 1e-12 else float(x)
    text = f"{x:#.{SIG_DIGITS}g}".rstrip(".")
    if "e" in text:
        mant, exp = text.split("e")
        text = rf"{mant}\times 10^{{{int(exp)}}}"
    text = text.replace("-", "{-}")
    return f"{text}\\,\\mathrm{{{unit}}}" if unit else text


def _arrow(ax: Axes, tail: np.ndarray, vec: np.ndarray, color: str, *, lw: float = 2.0,
           z: float = 5.0, head: float = 12.0, gid: str | None = None) -> None:
    from matplotlib import patches

    if float(np.hypot(vec[0], vec[1])) < 1e-9:
        return
    ax.add_patch(patches.FancyArrowPatch(
        (float(tail[0]), float(tail[1])), (float(tail[0] + vec[0]), float(tail[1] + vec[1])),
        arrowstyle="-|>", mutation_scale=head, lw=lw, color=color, zorder=z,
        shrinkA=0.0, shrinkB=0.0, gid=gid))


class _Placer:
    """Greedy label placement: a movable label takes the nearest free spot around its anchor."""

    def __init__(self, clearance: float) -> None:
        self.clearance = clearance  # [m] minimum distance between label centres
        self.taken: list[np.ndarray] = []

    def place(self, at: np.ndarray, movable: bool,
              candidates: Sequence[np.ndarray] = ()) -> np.ndarray:
        """The spot for a label anchored at ``at``: ``candidates`` in order, then rings round it."""
        spot = np.asarray(at, dtype=float)[:2]
        if movable:
            rings = [spot, *(np.asarray(c)[:2] for c in candidates)] + [
                spot + k * self.clearance * 0.6 * np.array([math.cos(a), math.sin(a)])
                for k in (1, 2, 3) for a in np.linspace(0.0, 2 * math.pi, 12, endpoint=False)]
            for cand in rings:
                if all(np.hypot(*(cand - t)) >= self.clearance for t in self.taken):
                    spot = cand
                    break
        self.taken.append(spot)
        return spot


def _label(ax: Axes, at: np.ndarray, text: str, color: str, *, size: float = 12.0,
           placer: _Placer, movable: bool = False,
           candidates: Sequence[np.ndarray] = ()) -> np.ndarray:
    p = placer.place(at, movable, candidates)
    ax.text(float(p[0]), float(p[1]), text, color=color, fontsize=size, ha="center",
            va="center", zorder=9)
    return p


def _axis_marker(ax: Axes, at: np.ndarray, out_of_page: bool, color: str, size: float) -> None:
    """⊙ (axis toward the viewer) or ⊗ (away from the viewer) at ``at``."""
    ax.plot([at[0]], [at[1]], marker="o", ms=size, mfc="white", mec=color, mew=1.2, zorder=7)
    ax.plot([at[0]], [at[1]], marker="." if out_of_page else "x", ms=size * 0.55, color=color,
            mew=1.2, zorder=8)


def _frame(ax: Axes, T: np.ndarray, index: int, length: float, *, color: str, lw: float,
           label_size: float, points: list[np.ndarray], normal_at: np.ndarray,
           placer: _Placer) -> None:
    """One coordinate frame: in-plane axes as arrows, the axis normal to the page as ⊙ / ⊗.

    The ⊙ / ⊗ is drawn at ``origin + normal_at`` so that frames sharing an origin stay legible.
    """
    origin = T[:3, 3]
    for k, name in enumerate("xyz"):
        axis = T[:3, k]
        text = f"${name}_{{{index}}}$"
        if abs(axis[2]) > 0.5:
            spot = origin[:2] + normal_at
            _axis_marker(ax, spot, axis[2] > 0, color, 7.0)
            side = normal_at / max(float(np.hypot(*normal_at)), 1e-12)
            _label(ax, spot + 0.3 * length * side, text, color, size=label_size, placer=placer)
            points.append(spot + 0.45 * length * side)
        else:
            vec = length * axis[:2]
            _arrow(ax, origin[:2], vec, color, lw=lw, z=7.5, head=8.0)
            _label(ax, origin[:2] + vec * 1.22, text, color, size=label_size, placer=placer)
            points.append(origin[:2] + vec * 1.3)


def _arc(ax: Axes, center: np.ndarray, *, radius: float, sweep: float, start: float,
         color: str, lw: float, gid: str | None = None) -> np.ndarray:
    """A moment arc about z0: counter-clockwise for ``sweep > 0`` [rad]; returns its mid point."""
    from matplotlib import patches

    n = max(8, int(abs(sweep) / 0.05))
    a = start + np.linspace(0.0, sweep, n)
    xs, ys = center[0] + radius * np.cos(a), center[1] + radius * np.sin(a)
    ax.plot(xs, ys, color=color, lw=lw, solid_capstyle="butt", zorder=6, gid=gid)
    ax.add_patch(patches.FancyArrowPatch((xs[-2], ys[-2]), (xs[-1], ys[-1]), arrowstyle="-|>",
                                         mutation_scale=11, lw=lw, color=color, zorder=6,
                                         shrinkA=0, shrinkB=0))
    mid = start + 0.5 * sweep
    return center + radius * np.array([math.cos(mid), math.sin(mid)])


def _com_symbol(ax: Axes, at: np.ndarray, r: float) -> None:
    """The engineering centre-of-mass symbol: a circle with two black quarters."""
    from matplotlib import patches

    x, y = float(at[0]), float(at[1])
    ax.add_patch(patches.Circle((x, y), r, fc="white", ec="black", lw=0.9, zorder=8))
    for theta1 in (0.0, 180.0):
        ax.add_patch(patches.Wedge((x, y), r, theta1, theta1 + 90.0, fc="black", ec="black",
                                   lw=0.0, zorder=8))


def figure_drawing(state: LabState) -> ArmDrawing:
    """The drawing model of the arm figure at ``state`` (``app.drawing``): the quantities at it,
    round scales for its longest arrows (``print_scales``) and arcs sized by the reach."""
    x = quantities_at(state.q, state.qd, state.qdd, state.arm)
    return arm_drawing(x, print_scales(x), PRINT_ARCS)


def arm_figure(state: LabState, *, size: tuple[float, float] = (7.0, 6.0),
               title: str | None = None) -> Figure:
    """The arm at ``state`` as a matplotlib figure (call ``figure_bytes`` to save it).

    Draws ``figure_drawing(state)``: links, joints, COMs, the base frame, the DH frames 1-3, the
    Newton-Euler forces f_i and moments τ_i (τ_1 and τ_2 about the base, τ_3 about joint 3, as
    in the seed), the gravity arrow, and optionally the COM velocities and accelerations, with
    a legend giving every arrow layer's scale. ``state.view`` chooses the layers. Every arrow
    and arc carries a ``gid`` (``force-f1``, ``moment-tau2``, ``velocity-v3`` ...), which
    becomes its element id in the SVG.

    Parameters
    ----------
    state : LabState
    size : (float, float)
        Width [inch] of the figure (the height follows the drawing's aspect ratio).
    title : str, optional
        A title above the drawing (mathtext allowed).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    with _rendering():
        d = figure_drawing(state)
        fig = Figure(figsize=size, layout="constrained")
        if not d.seed:
            chain = _ChainSheet(fig.add_subplot(), d)
            _draw_layers(chain, state, arm=_draw_chain_arm, frames=_draw_chain_frames,
                         forces=_draw_chain_forces, moments=_draw_chain_moments)
            _finish(fig, chain, state, box=_chain_margins(chain, state), width=size[0],
                    title=title)
            return fig
        sheet = _Sheet(fig.add_subplot(), d)
        _draw_layers(sheet, state, arm=_draw_arm, frames=_draw_frames, forces=_draw_forces,
                     moments=_draw_moments)
        box = _draw_margins(sheet, state)
        _finish(fig, sheet, state, box=box, width=size[0], title=title)
        return fig


class _Sheet:
    """The axes of an arm figure and what its parts share: the drawing, the points the view
    must show, the labels placed so far and the legend's entries."""

    def __init__(self, ax: Axes, d: ArmDrawing) -> None:
        from matplotlib.lines import Line2D

        ax.set_aspect("equal")
        ax.set_axis_off()
        self.ax, self.d, self.reach = ax, d, d.reach
        g = d.geo
        self.base, self.joint2, self.joint3, self.tip = (
            g.base[:2], g.sleeve_end[:2], g.joint3[:2], g.ee[:2])
        self.coms = g.com[:, :2]
        self.u1, self.u13 = g.u1[:2], g.u13[:2]
        self.normal = np.array([-self.u1[1], self.u1[0]])
        self.pts: list[np.ndarray] = [self.base, self.joint2, self.joint3, self.tip, *self.coms]
        self.placer = _Placer(0.075 * self.reach)
        self.placer.taken.extend([self.base, self.joint3, self.tip, *self.coms])
        self.legend: list[Any] = [Line2D([], [], color=c, lw=6,
                                         label=f"link {i + 1} ({LINK_COLOR_NAMES[i]})")
                                  for i, c in enumerate(_LINKS)]
        self.legend.append(Line2D([], [], ls="", marker="o", mfc="white", mec="black", ms=8,
                                  label="centre of mass"))

    def legend_line(self, color: str, lw: float, label: str) -> None:
        from matplotlib.lines import Line2D

        self.legend.append(Line2D([], [], color=color, lw=lw, label=label))

    @staticmethod
    def flat(vectors: np.ndarray) -> np.ndarray:
        """Vectors of frame 0 (n, 3) as drawn on the page (the plane of motion), (n, 2)."""
        return np.asarray(vectors)[:, :2]


class _ChainSheet:
    """The axes of the figure of an arm other than the seed's, seen as the 3D view shows it
    (``app.geometry.view_basis``: face-on for a planar arm). Points are drawn in the view's
    coordinates (right, screen up, toward the viewer): ``p`` and ``vec`` give their first two."""

    def __init__(self, ax: Axes, d: ArmDrawing) -> None:
        from matplotlib.lines import Line2D

        ax.set_aspect("equal")
        ax.set_axis_off()
        right, _, toward = view_basis(d.x.arm)
        self.V = np.array([right, np.cross(right, -toward), toward])
        self.ax, self.d, self.reach, self.n = ax, d, d.reach, d.x.arm.n
        c = d.chain
        self.pts: list[np.ndarray] = [self.p(v) for v in c.points()]
        self.coms = np.array([self.p(v) for v in c.com])
        self.placer = _Placer(0.075 * self.reach)
        self.placer.taken.extend([self.p(v) for v in [*c.origins, *c.com]])
        self.legend: list[Any] = [Line2D([], [], color=_ARM_LINKS[i], lw=6,
                                         label=f"link {i + 1} ({ARM_LINK_COLOR_NAMES[i]})")
                                  for i in range(self.n)]
        self.legend.append(Line2D([], [], ls="", marker="o", mfc="white", mec="black", ms=8,
                                  label="centre of mass"))

    def p(self, point: np.ndarray) -> np.ndarray:
        """Where a point of frame 0 is on the page, shape (2,) [m]."""
        return (self.V @ np.asarray(point, dtype=float))[:2]

    def vec(self, v: np.ndarray) -> np.ndarray:
        return (self.V @ np.asarray(v, dtype=float))[:2]

    def flat(self, vectors: np.ndarray) -> np.ndarray:
        """Vectors of frame 0 (n, 3) as seen on the page, (n, 2)."""
        return (np.asarray(vectors, dtype=float) @ self.V.T)[:, :2]

    def frame(self, T: np.ndarray) -> np.ndarray:
        """T_0^i in the view's coordinates (its third axis out of the page), shape (4, 4)."""
        out = np.eye(4)
        out[:3, :3] = self.V @ T[:3, :3]
        out[:3, 3] = self.V @ T[:3, 3]
        return out

    def legend_line(self, color: str, lw: float, label: str) -> None:
        from matplotlib.lines import Line2D

        self.legend.append(Line2D([], [], color=color, lw=lw, label=label))


def _draw_layers(sh: Any, state: LabState, *, arm: Callable[[Any], None],
                 frames: Callable[[Any, bool], None], forces: Callable[[Any], None],
                 moments: Callable[[Any], None]) -> None:
    """Every layer of a sheet, the seed's or another arm's (each kind its own drawing
    functions), as ``state.view`` asks: the arm, its frames, forces, moments, COM vectors."""
    arm(sh)
    frames(sh, bool(state.view["show_frames"]))
    if state.view["show_forces"]:
        forces(sh)
    if state.view["show_moments"]:
        moments(sh)
    _draw_com_vectors(sh, state.view)


_PART_WIDTH = {"link": 7.0, "sleeve": 11.0, "rod": 5.5, "axis": 3.0}


def _draw_chain_arm(sh: _ChainSheet) -> None:
    """The links along their DH offsets, the sleeves and rods of prismatic joints with their
    strokes, revolute joints' axes, the ground, the joints, the tool and the COMs."""
    from matplotlib import patches

    ax, reach, c = sh.ax, sh.reach, sh.d.chain
    for k, part in enumerate(c.parts):
        a, b = sh.p(part.a), sh.p(part.b)
        if float(np.hypot(*(b - a))) < 1e-9:
            continue
        color = ("#3c3c3c" if part.kind == "axis" else
                 _ARM_LINKS[part.link - 1] if part.link > 0 else "#8a8a8a")
        ax.plot(*np.array([a, b]).T, color=color, lw=_PART_WIDTH[part.kind],
                solid_capstyle="round" if part.kind == "link" else "butt",
                zorder=3 if part.kind == "rod" else 2, alpha=0.9 if part.kind == "sleeve" else 1,
                gid=f"{part.kind}-{part.link}-{k}")
    for i, lo, hi in c.strokes:
        _chain_stroke(sh, i, sh.p(lo), sh.p(hi))
    _draw_ground(sh)
    for i, joint in enumerate(sh.d.x.arm.joints):
        at = sh.p(c.joints[i])
        if joint.type == "R":
            ax.add_patch(patches.Circle((float(at[0]), float(at[1])), 0.022 * reach,
                                        fc="white", ec="black", lw=1.3, zorder=9))
        else:
            ax.add_patch(patches.Rectangle((float(at[0]) - 0.012 * reach,
                                            float(at[1]) - 0.012 * reach),
                                           0.024 * reach, 0.024 * reach, fc="white",
                                           ec="black", lw=1.1, zorder=9))
    tip = sh.p(c.origins[-1])
    ax.plot([tip[0]], [tip[1]], marker="o", ms=4, color="black", zorder=9)
    for com in c.com:
        _com_symbol(ax, sh.p(com), 0.018 * reach)


def _chain_stroke(sh: _ChainSheet, i: int, lo: np.ndarray, hi: np.ndarray) -> None:
    """The stroke of prismatic joint i (1-based): ticks at both ends, a dotted line beside."""
    along = hi - lo
    n = float(np.hypot(*along))
    normal = np.array([-along[1], along[0]]) / n if n > 1e-9 else np.array([0.0, 1.0])
    off = 0.035 * sh.reach * normal
    color = _ARM_LINKS[i - 1]
    for c in (lo, hi):
        sh.ax.plot(*np.array([c - off, c + off]).T, color=color, lw=1.2, zorder=2)
    sh.ax.plot(*np.array([lo + off, hi + off]).T, color=color, lw=0.8, ls=":", zorder=2,
               gid=f"stroke-{i}")


def _draw_chain_frames(sh: _ChainSheet, show_dh: bool) -> None:
    """Frame 0 (always) and the DH frames 1..n; an axis normal to the page as ⊙ / ⊗ beside
    its origin, on the side away from the link that ends there."""
    L = 0.16 * sh.reach
    c = sh.d.chain
    _frame(sh.ax, sh.frame(c.frames[0]), 0, L, color="black", lw=1.6, label_size=12,
           points=sh.pts, normal_at=0.45 * L * np.array([-1.0, 0.55]), placer=sh.placer)
    if not show_dh:
        return
    for i in range(1, sh.n + 1):
        link = sh.p(c.origins[i]) - sh.p(c.origins[i - 1])
        n = float(np.hypot(*link))
        side = (np.array([link[1], -link[0]]) / n if n > 1e-9
                else np.array([-1.0, 0.55]) / math.hypot(1.0, 0.55))
        _frame(sh.ax, sh.frame(c.frames[i]), i, 0.7 * L, color=_FRAME, lw=1.0, label_size=10,
               points=sh.pts, normal_at=0.4 * L * side, placer=sh.placer)


def _labelled_force(sh: Any, i: int, at: np.ndarray, vec: np.ndarray, color: str) -> None:
    """Force f_{i+1} as an arrow from ``at`` along ``vec`` (page coordinates), its label in the
    link's ``color`` at the first free place near the tip (a ``_Sheet`` or ``_ChainSheet``)."""
    reach = sh.reach
    _arrow(sh.ax, at, vec, _FORCE, lw=2.2, gid=f"force-f{i + 1}")
    unit = vec / np.hypot(*vec)
    side = np.array([-unit[1], unit[0]])
    near = [at + vec + 0.07 * reach * (a * unit + b * side)
            for a, b in ((0, 1), (0, -1), (1, 1), (1, -1), (2, 0), (-1, 1), (-1, -1))]
    lab = _label(sh.ax, at + vec + 0.07 * reach * unit, f"$f_{{{i + 1}}}$", color,
                 size=14, placer=sh.placer, movable=True, candidates=near)
    sh.pts.extend([at + vec, lab])


def _draw_chain_forces(sh: _ChainSheet) -> None:
    """The Newton-Euler forces f_i (on link i by link i−1) at the joints, as seen."""
    f = sh.d.forces
    mags = f.magnitude
    for i in range(sh.n):
        at, vec = sh.p(f.tail[i]), sh.vec(f.vector[i])
        if mags[i] <= 1e-9 * max(1.0, float(mags.max())) or float(np.hypot(*vec)) < 1e-9:
            continue
        _labelled_force(sh, i, at, vec, _ARM_LINKS[i])
    sh.legend_line(_FORCE, 2.2, f"forces $f_i$: 1 m of arrow = {_fmt_scale(f.scale)} N")


def _draw_chain_moments(sh: _ChainSheet) -> None:
    """The Newton-Euler moments τ_i as arcs about their own axes, as seen (an ellipse when
    the axis is not normal to the page)."""
    from matplotlib import patches

    m, reach = sh.d.moment_arcs, sh.reach
    for i in range(sh.n):
        if abs(float(m.sweep[i])) < 1e-6:
            continue
        k = max(8, int(abs(float(m.sweep[i])) / 0.05))
        pts = np.array([sh.p(v) for v in m.points(i, k)])
        sh.ax.plot(*pts.T, color=_MOMENT, lw=1.6, solid_capstyle="butt", zorder=6,
                   gid=f"moment-tau{i + 1}")
        sh.ax.add_patch(patches.FancyArrowPatch(tuple(pts[-2]), tuple(pts[-1]),
                                                arrowstyle="-|>", mutation_scale=11, lw=1.6,
                                                color=_MOMENT, zorder=6, shrinkA=0, shrinkB=0))
        out = pts[-1] - sh.p(m.center[i])
        out = out / max(float(np.hypot(*out)), 1e-12)
        around = [pts[-1] + 0.06 * reach * out * s for s in (1.0, 1.6, 2.2)] + list(pts[::-3])
        lab = _label(sh.ax, around[0], f"$\\tau_{{{i + 1}}}$", _ARM_LINKS[i], size=13,
                     placer=sh.placer, movable=True, candidates=around[1:])
        sh.pts.extend([*pts[[0, -1]], lab])
    how = ("counter-clockwise = +$z_0$" if is_planar(sh.d.x.arm)
           else "right-handed about each moment's axis")
    sh.legend_line(_MOMENT, 1.6, f"moments $\\tau_i$ (arcs, {how}): "
                                 f"quarter turn = {_fmt_scale(m.scale)} N m")


def _chain_margins(sh: _ChainSheet, state: LabState) -> tuple[np.ndarray, np.ndarray]:
    """Gravity (top right, along g as seen, or a note that it is off) and the scale bar;
    returns the drawing's lower-left and upper-right corners [m]."""
    ax, reach = sh.ax, sh.reach
    pts = np.array(sh.pts)
    lo, hi = pts.min(axis=0) - 0.08 * reach, pts.max(axis=0) + 0.08 * reach
    g = np.asarray(state.arm.gravity, dtype=float)
    mag = float(np.linalg.norm(g))
    seen = sh.vec(g)
    if state.view["show_gravity"] and mag > 0 and float(np.hypot(*seen)) > 1e-9:
        g_at = np.array([hi[0], hi[1]])
        _arrow(ax, g_at, 0.16 * reach * seen / float(np.hypot(*seen)), _GRAVITY, lw=2.0)
        ax.text(float(g_at[0]) + 0.04 * reach, float(g_at[1]) - 0.08 * reach,
                f"$g = {_num(mag, 'm/s^2')}$", color=_GRAVITY, fontsize=10, ha="left",
                va="center")
        hi = hi + np.array([0.22 * reach, 0.0])
    elif mag == 0:
        ax.text(float(hi[0]), float(hi[1]), "gravity off", color=_GRAVITY, fontsize=10,
                ha="right", va="top")
    bar = nice_ceil(0.2 * reach) if reach > 0 else 0.1
    y_bar = lo[1] - 0.02 * reach
    ax.plot([lo[0], lo[0] + bar], [y_bar, y_bar], color="black", lw=2.0, solid_capstyle="butt")
    ax.text(float(lo[0] + bar / 2), float(y_bar - 0.035 * reach), f"{_fmt_scale(bar)} m",
            fontsize=9, ha="center", va="top")
    return lo - np.array([0.0, 0.09 * reach]), hi


def _draw_arm(sh: _Sheet) -> None:
    """The links (the sleeve of link 1, the rod of link 2 sliding in it, link 3 on joint 3),
    the stroke of joint 2, the ground, the joints, the end effector and the COMs."""
    ax, reach, g = sh.ax, sh.reach, sh.d.geo
    lw_link = 11.0
    ax.plot(*np.array([sh.base, sh.joint2]).T, color=_LINKS[0], lw=lw_link,
            solid_capstyle="butt", zorder=2, alpha=0.9, gid="link-1")
    ax.plot(*np.array([g.rod_start[:2], sh.joint3]).T, color=_LINKS[1], lw=lw_link * 0.5,
            solid_capstyle="butt", zorder=3, gid="link-2")
    ax.plot(*np.array([sh.joint3, sh.tip]).T, color=_LINKS[2], lw=lw_link * 0.7,
            solid_capstyle="round", zorder=3, gid="link-3")
    # The stroke of joint 2: where joint 3 sits at q2_min and at q2_max.
    stroke = np.array([g.stroke[0][:2], g.stroke[1][:2]])
    for c in stroke:
        ax.plot(*np.array([c - 0.035 * reach * sh.normal, c + 0.035 * reach * sh.normal]).T,
                color=_LINKS[1], lw=1.2, zorder=2)
    ax.plot(*(stroke + 0.035 * reach * sh.normal).T, color=_LINKS[1], lw=0.8, ls=":",
            zorder=2, gid="stroke")
    _draw_ground(sh)
    _draw_joints(sh)


def _draw_ground(sh: _Sheet | _ChainSheet) -> None:
    """Hatched ground under joint 1."""
    from matplotlib import patches

    ax, g_w = sh.ax, 0.09 * sh.reach
    ax.add_patch(patches.Polygon([[0.0, 0.0], [-g_w * 0.6, -g_w], [g_w * 0.6, -g_w]],
                                 closed=True, fc="#d0d0d0", ec="black", lw=0.9, zorder=1))
    ax.plot([-g_w, g_w], [-g_w, -g_w], color="black", lw=1.2, zorder=1)
    for k in range(6):
        x0 = -g_w + k * g_w * 0.4
        ax.plot([x0, x0 - 0.15 * g_w], [-g_w, -1.25 * g_w], color="black", lw=0.8, zorder=1)
    sh.pts.append(np.array([0.0, -1.3 * g_w]))


def _draw_joints(sh: _Sheet) -> None:
    """Revolute joints as circles, the prismatic joint as a square, the tool, the COMs."""
    from matplotlib import patches

    ax, reach = sh.ax, sh.reach
    for j in (sh.base, sh.joint3):
        ax.add_patch(patches.Circle((float(j[0]), float(j[1])), 0.022 * reach, fc="white",
                                    ec="black", lw=1.3, zorder=9))
    ax.add_patch(patches.Rectangle((float(sh.joint2[0]) - 0.012 * reach,
                                    float(sh.joint2[1]) - 0.012 * reach),
                                   0.024 * reach, 0.024 * reach, angle=0.0,
                                   rotation_point="center", fc="white", ec="black", lw=1.1,
                                   zorder=9))
    ax.plot([sh.tip[0]], [sh.tip[1]], marker="o", ms=4, color="black", zorder=9)
    for c in sh.coms:
        _com_symbol(ax, c, 0.018 * reach)


def _draw_frames(sh: _Sheet, show_dh: bool) -> None:
    """Base frame 0 (always) and the DH frames 1-3; the page normals (z0, y1, z2, z3) as ⊙
    markers beside each origin, on the side away from the links."""
    L = 0.16 * sh.reach  # length of a frame axis [m]
    _frame(sh.ax, np.eye(4), 0, L, color="black", lw=1.6, label_size=12, points=sh.pts,
           normal_at=0.45 * L * np.array([-1.0, 0.55]), placer=sh.placer)
    if not show_dh:
        return
    back = -sh.u1  # behind link 1
    side3 = -np.array([sh.u13[1], -sh.u13[0]])  # beside link 3, toward its left
    offsets = (0.45 * L * (back + sh.normal) / math.sqrt(2) * 1.6, 0.4 * L * -sh.normal,
               0.4 * L * side3)
    for i in range(3):
        _frame(sh.ax, sh.d.geo.frames[i], i + 1, 0.7 * L, color=_FRAME, lw=1.0, label_size=10,
               points=sh.pts, normal_at=offsets[i], placer=sh.placer)


def _draw_forces(sh: _Sheet) -> None:
    """The Newton-Euler forces f_i (on link i by link i-1), at joints 1, 2, 3."""
    f = sh.d.forces
    tails, vectors = f.tail[:, :2], f.vector[:, :2]
    mags = np.hypot(f.value[:, 0], f.value[:, 1])
    for i in range(3):
        at, vec = tails[i], vectors[i]
        if mags[i] <= 1e-9 * max(1.0, float(mags.max())):
            continue
        _labelled_force(sh, i, at, vec, _LINKS[i])
    sh.legend_line(_FORCE, 2.2, f"forces $f_i$: 1 m of arrow = {_fmt_scale(f.scale)} N")


def _draw_moments(sh: _Sheet) -> None:
    """The Newton-Euler moments τ_i along z0 (all three are normal to the page), as arcs."""
    m, reach = sh.d.moments, sh.reach
    for i in range(3):
        sweep, start = float(m.sweep[i]), float(m.start[i])
        center, radius = m.center[i, :2], float(m.radius[i])
        if abs(sweep) < 1e-6:
            continue
        _arc(sh.ax, center, radius=radius, sweep=sweep, start=start, color=_MOMENT, lw=1.6,
             gid=f"moment-tau{i + 1}")
        # The label just past the arrow head, or further along / beside the arc if taken.
        step = math.copysign(0.07 * reach / radius, sweep)
        around = [center + rr * np.array([math.cos(a), math.sin(a)])
                  for k in range(1, 8) for rr in (radius, radius + 0.05 * reach)
                  for a in (start + sweep + k * step, start - k * step)]
        lab = _label(sh.ax, around[0], f"$\\tau_{{{i + 1}}}$", _LINKS[i], size=13,
                     placer=sh.placer, movable=True, candidates=around[1:])
        sh.pts.extend([center + radius * np.ones(2), center - radius * np.ones(2), lab])
    sh.legend_line(_MOMENT, 1.6, f"moments $\\tau_i$ (arcs, counter-clockwise = +$z_0$): "
                                 f"quarter turn = {_fmt_scale(m.scale)} N m")


def _draw_com_vectors(sh: _Sheet | _ChainSheet, view: dict[str, Any]) -> None:
    """COM velocities v_ci = J_vi q̇ (eq. 2) and accelerations a_ci (Newton-Euler, frame 0)."""
    for key, name, sym, unit, color in (
            ("show_velocities", "velocity", "v", "m/s", _VELOCITY),
            ("show_accelerations", "acceleration", "a", "m/s$^2$", _ACCEL)):
        if not view[key]:
            continue
        arrows = sh.d.velocities if name == "velocity" else sh.d.accelerations
        vectors = sh.flat(arrows.vector)
        for i in range(len(sh.coms)):
            _arrow(sh.ax, sh.coms[i], vectors[i], color, lw=1.6, gid=f"{name}-{sym}{i + 1}")
            sh.pts.append(sh.coms[i] + vectors[i])
        sh.legend_line(color, 1.6, f"COM {name} ${sym}_{{c,i}}$: 1 m = "
                                   f"{_fmt_scale(arrows.scale)} {unit}")


def _draw_margins(sh: _Sheet, state: LabState) -> tuple[np.ndarray, np.ndarray]:
    """Gravity (top right, or a note that it is off) and the scale bar, round what is drawn;
    returns the drawing's lower-left and upper-right corners [m]."""
    ax, p, reach = sh.ax, state.params, sh.reach
    pts_arr = np.array(sh.pts)
    lo, hi = pts_arr.min(axis=0), pts_arr.max(axis=0)
    pad = 0.08 * reach
    lo, hi = lo - pad, hi + pad
    if state.view["show_gravity"] and not p.horizontal:
        g_at = np.array([hi[0], hi[1]])
        _arrow(ax, g_at, np.array([0.0, -0.16 * reach]), _GRAVITY, lw=2.0)
        ax.text(float(g_at[0]) + 0.04 * reach, float(g_at[1]) - 0.08 * reach,
                f"$g = {_num(p.g, 'm/s^2')}$", color=_GRAVITY, fontsize=10, ha="left",
                va="center")
        hi = hi + np.array([0.22 * reach, 0.0])
    elif p.horizontal:
        ax.text(float(hi[0]), float(hi[1]), "horizontal plane: gravity off", color=_GRAVITY,
                fontsize=10, ha="right", va="top")
    # Scale bar: the drawing is in metres.
    bar = nice_ceil(0.2 * reach) if reach > 0 else 0.1
    y_bar = lo[1] - 0.02 * reach
    ax.plot([lo[0], lo[0] + bar], [y_bar, y_bar], color="black", lw=2.0, solid_capstyle="butt")
    ax.text(float(lo[0] + bar / 2), float(y_bar - 0.035 * reach), f"{_fmt_scale(bar)} m",
            fontsize=9, ha="center", va="top")
    return lo - np.array([0.0, 0.09 * reach]), hi


def _finish(fig: Figure, sh: _Sheet | _ChainSheet, state: LabState, *,
            box: tuple[np.ndarray, np.ndarray], width: float, title: str | None) -> None:
    """Limits, legend, the figure's size (the drawing fills the width; the height follows its
    aspect ratio) and the caption with the state."""
    lo, hi = box
    sh.ax.set_xlim(float(lo[0]), float(hi[0]))
    sh.ax.set_ylim(float(lo[1]), float(hi[1]))
    fig.legend(handles=sh.legend, loc="outside lower center", ncols=2, fontsize=8.5,
               frameon=False)
    height = min(max(width * float(hi[1] - lo[1]) / float(hi[0] - lo[0]), 0.45 * width),
                 1.4 * width)
    fig.set_size_inches(width, height + 0.25 * len(sh.legend) / 2 + 0.9)
    caption = _caption(state)
    if title:
        caption = title + "\n" + caption
    fig.suptitle(caption, fontsize=9, linespacing=1.6)


def _caption(state: LabState) -> str:
    """q, q̇ and q̈ of ``state``, each joint in its unit (rad or m, per second, per second²)."""
    types = state.arm.types
    rows = []
    for sym, values, per in (("q", state.q, ""), ("\\dot q", state.qd, "/s"),
                             ("\\ddot q", state.qdd, "/s^2")):
        cells = ",\\ ".join(_num(v, ("m" if t == "P" else "rad") + per)
                             for v, t in zip(values, types))
        rows.append(f"${sym} = ({cells})$")
    return "\n".join(rows)


def _fmt_scale(x: float) -> str:
    """A 1-2-5 scale value without noise: 20, 0.5, 0.002, 1e+04 → "10000"."""
    return f"{x:.12g}" if 1e-4 <= abs(x) < 1e6 else f"{x:.0e}"


def simulation_figure(t: Any, q: Any, kinetic: Any, potential: Any, *, params: Any = None,
                      arm: Any = None, events: Sequence[Any] = (), title: str | None = None,
                      size: tuple[float, float] = (7.0, 6.5)) -> Figure:
    """q(t) and the energies T(t), V(t), E = T + V of a simulation (or of the live history).

    Parameters
    ----------
    t : array_like, shape (N,)
        Time [s].
    q : array_like, shape (N, n)
        Joint positions [rad for a revolute joint, m for a prismatic one].
    kinetic, potential : array_like, shape (N,)
        T and V [J] (seed eq. 23 for V).
    params : RPRParams, optional
        The seed's arm (n = 3, joints R, P, R): its stroke limits of q2 are drawn.
    arm : Arm, optional
        Any other arm: its joint types sort the curves into angles and lengths, and the strokes
        of its prismatic joints are drawn. Without ``params`` or ``arm``, the seed's joints.
    events : sequence
        Objects with attributes ``t`` and ``limit`` (end-stop events), drawn as dotted lines.
    """
    seed = arm is None or getattr(arm, "rpr", None) is not None
    types = "RPR" if seed else arm.types
    if seed and params is None and arm is not None:
        params = arm.rpr
    limits = ([None, (params.q2_min, params.q2_max), None] if params is not None
              else [None] * 3) if seed else list(arm.limits)
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float).reshape(-1, len(types))
    T = np.asarray(kinetic, dtype=float)
    V = np.asarray(potential, dtype=float)
    if not (len(t) == len(q) == len(T) == len(V)):
        raise ValueError(f"t, q, kinetic and potential must have the same length "
                         f"(got {len(t)}, {len(q)}, {len(T)}, {len(V)})")
    from matplotlib.figure import Figure

    with _rendering():
        fig = Figure(figsize=size, layout="constrained")
        kinds = [k for k in "RP" if k in types]
        axes = fig.subplots(len(kinds) + 1, 1, sharex=True)
        for ax, kind in zip(axes, kinds):
            _joint_curves(ax, t, q, types, kind=kind, limits=limits)
        ax_e = axes[-1]
        E = T + V
        ax_e.plot(t, T, color=_VELOCITY, lw=1.2, label="$T$")
        ax_e.plot(t, V, color=_GRAVITY, lw=1.2, label="$V$")
        ax_e.plot(t, E, color="black", lw=1.8, label="$E = T + V$")
        ax_e.set_ylabel("energy [J]")
        ax_e.set_xlabel("$t$ [s]")
        for ev in events:
            for ax in axes:
                ax.axvline(float(ev.t), color=_FORCE, lw=0.8, ls=":")
        for ax in axes:
            ax.grid(True, color="#e0e0e0", lw=0.6)
            ax.legend(loc="best", fontsize=8.5, framealpha=0.85, edgecolor="none", ncols=3)
            if len(t):
                ax.set_xlim(float(t[0]), float(t[-1]) if t[-1] > t[0] else float(t[0]) + 1.0)
        if title:
            axes[0].set_title(title)
        return fig


def _joint_curves(ax: Any, t: np.ndarray, q: np.ndarray, types: str, *, kind: str,
                  limits: Sequence[Any]) -> None:
    """The curves q_i(t) of the joints of one ``kind`` ("R": angles, "P": lengths) on ``ax``,
    each in its link's colour, with the strokes of the prismatic ones dashed."""
    joints = [i for i, k in enumerate(types) if k == kind]
    for i in joints:
        ax.plot(t, q[:, i], color=_ARM_LINKS[i], lw=1.6, label=f"$q_{i + 1}$")
    if kind == "R":
        ax.set_ylabel("angle [rad]")
        return
    ax.set_ylabel(f"$q_{joints[0] + 1}$ [m]" if len(joints) == 1 else "length [m]")
    first = True
    for i in joints:
        for lim in limits[i] or ():
            ax.axhline(lim, color=_ARM_LINKS[i], lw=0.8, ls="--",
                       label="stroke limits" if first else None)
            first = False


def figure_bytes(fig: Figure, fmt: str, *, dpi: float = 200.0) -> bytes:
    """``fig`` saved as ``"svg"``, ``"pdf"`` or ``"png"``, byte-identical for the same figure."""
    if fmt not in FORMATS:
        raise ValueError(f"unknown figure format {fmt!r}; known: {', '.join(FORMATS)}")
    buf = io.BytesIO()
    with _rendering():
        fig.savefig(buf, format=fmt, dpi=dpi, metadata=_METADATA[fmt], facecolor="white",
                    bbox_inches="tight", pad_inches=0.08)
    return buf.getvalue()
