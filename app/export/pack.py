"""Every export of one state as named files, and the "figure pack" zip that holds them.

``export_files`` is the one place that decides what an export contains; the CLI writes its result
into a directory, the app's Export panel zips it for a browser download. The same state (and the
same options) gives byte-identical files, and ``zip_bytes`` fixes every zip timestamp, so the
same pack is byte-identical too.
"""

from __future__ import annotations

import io
import zipfile
from collections.abc import Callable, Mapping, Sequence
from typing import Any
from urllib.parse import urlsplit

import numpy as np
from PIL import Image, ImageDraw, ImageFont, UnidentifiedImageError

from app.export import figures
from app.export.latex import dynamics_latex
from app.legend import BOX, PAD_X, RADIUS, Line
from app.style import SIG_DIGITS
from rpr_core.lab_state import LabState
from rpr_core.simulation import simulate

__all__ = [
    "BACKGROUNDS",
    "DEFAULT_DURATION",
    "decode_render",
    "draw_legend",
    "export_files",
    "history_plot",
    "screenshot_png",
    "simulate_state",
    "simulation_plot",
    "state_from_text",
    "state_link",
    "zip_bytes",
]

DEFAULT_DURATION = 5.0  # length of the exported simulation [s]
BACKGROUNDS = ("white", "transparent")
_ZIP_DATE = (1980, 1, 1, 0, 0, 0)  # the earliest date a zip can hold: no build time in the pack


def simulate_state(state: LabState, duration: float = DEFAULT_DURATION) -> Any:
    """Free motion (τ = 0) from ``state``'s q and q̇ for ``duration`` seconds, eq. (25).

    Returns the ``rpr_core.trajectory.SimulationResult`` (``t``, ``q``, ``kinetic``,
    ``potential``, ``events``, ``to_csv()``).
    """
    plant = state.params if state.arm.rpr is not None else state.arm
    return simulate(np.array(state.q), np.array(state.qd), float(duration), plant)


def simulation_plot(result: Any, state: LabState, *, title: str | None = None) -> Any:
    """The q(t) / E(t) figure of a ``SimulationResult``."""
    return figures.simulation_figure(result.t, result.q, result.kinetic, result.potential,
                                     arm=state.arm, events=getattr(result, "events", ()),
                                     title=title)


def export_files(state: LabState, *, duration: float = DEFAULT_DURATION,
                 digits: int = SIG_DIGITS, dpi: float = 200.0,
                 formats: tuple[str, ...] = ("svg", "pdf", "png"),
                 simulation: bool = True,
                 extra: Mapping[str, bytes] | None = None) -> dict[str, bytes]:
    """All exports of ``state``, as ``{file name: contents}`` in a fixed order.

    ``arm.{svg,pdf,png}`` (the arm with frames and Newton-Euler arrows), ``dynamics.tex``
    (D, C, g, τ symbolic and numeric), ``simulation.{svg,pdf,png}`` and ``simulation.csv`` (free
    motion for ``duration`` seconds; left out with ``simulation=False``), and ``state.json``
    (the state used, ``LabState`` format). ``extra`` files (e.g. the app's screenshot) are added
    as given.
    """
    if not duration > 0.0:
        raise ValueError(f"duration must be > 0 s (got {duration!r})")
    files: dict[str, bytes] = {}
    skipped: list[str] = []
    _figure_files(files, skipped, "arm", lambda: figures.arm_figure(state), state,
                  formats=formats, dpi=dpi)
    files["dynamics.tex"] = dynamics_latex(state, digits=digits).encode("utf-8")
    if simulation:
        result = simulate_state(state, duration)
        title = f"Free motion ($\\tau = 0$) from the exported state, {duration:g} s"
        _figure_files(files, skipped, "simulation",
                      lambda: simulation_plot(result, state, title=title), state,
                      formats=formats, dpi=dpi)
        files["simulation.csv"] = result.to_csv().encode("utf-8")
    files["state.json"] = state.to_json().encode("utf-8")
    if skipped:
        files[NOTES] = ("Not exported:\n" + "".join(f"- {s}\n" for s in skipped)).encode()
    for name, data in (extra or {}).items():
        files[name] = bytes(data)
    return files


NOTES = "not-exported.txt"  # what an export of another arm than the seed's could not draw


def _figure_files(files: dict[str, bytes], skipped: list[str], name: str,
                  make: Callable[[], Any], state: LabState, *, formats: tuple[str, ...],
                  dpi: float) -> None:
    """``name.{fmt}`` of the figure ``make()`` into ``files``. For an arm other than the seed's
    that the figures cannot draw (yet), the failure is noted in ``skipped`` instead; for the
    seed's RPR it is raised."""
    try:
        fig = make()
        out = {f"{name}.{fmt}": figures.figure_bytes(fig, fmt, dpi=dpi) for fmt in formats}
    except Exception as e:
        if state.arm.rpr is not None:
            raise
        skipped.append(f"{name}.{{{','.join(formats)}}}: the figures cannot draw the arm "
                       f"{state.arm.name!r} ({type(e).__name__}: {e})")
        return
    files.update(out)


def zip_bytes(files: Mapping[str, bytes], *, folder: str = "rpr-lab-export") -> bytes:
    """The files as one deflated zip under ``folder/``, with fixed timestamps (reproducible)."""
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for name, data in files.items():
            info = zipfile.ZipInfo(f"{folder}/{name}" if folder else name, date_time=_ZIP_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, data)
    return buf.getvalue()


def history_plot(t: Any, q: Any, kinetic: Any, potential: Any, state: LabState) -> Any:
    """The live plots (q(t), energies) of the app's simulation history as a figure."""
    n = min(len(t), len(q), len(kinetic), len(potential))  # appended concurrently: trim
    return figures.simulation_figure(list(t)[:n], list(q)[:n], list(kinetic)[:n],
                                     list(potential)[:n], arm=state.arm,
                                     title="Simulation (live plots)")


def decode_render(png: bytes, *, width: int, height: int) -> Any:
    """The browser's PNG screenshot as an (H, W, 4) uint8 RGBA array, checked before decoding.

    The reply comes from the client: its declared size is read from the PNG header first and
    must be the size asked for, so a PNG that declares a huge image is never decoded.

    Raises
    ------
    ValueError
        Not a PNG, or not ``width`` × ``height`` pixels.
    """
    try:
        img = Image.open(io.BytesIO(png), formats=("PNG",))  # reads the header only
    except Image.DecompressionBombError:
        raise ValueError(f"the browser's screenshot declares far more than the {width} × "
                         f"{height} px asked for") from None
    except (UnidentifiedImageError, OSError) as e:
        raise ValueError(f"the browser's screenshot is not a PNG ({type(e).__name__})") from None
    with img:
        if img.size != (width, height):
            raise ValueError(f"the browser's screenshot is {img.size[0]} × {img.size[1]} px, "
                             f"not the {width} × {height} px asked for")
        try:
            rgba = np.asarray(img.convert("RGBA"))
        except (OSError, ValueError) as e:
            raise ValueError(f"the browser's screenshot could not be decoded "
                             f"({type(e).__name__})") from None
    return rgba


def screenshot_png(rgba: Any, *, background: str = "white",
                   legend: Sequence[Line] = ()) -> bytes:
    """A rendered frame (``decode_render``) as PNG bytes.

    Parameters
    ----------
    rgba : ndarray, shape (H, W, 4) or (H, W, 3), uint8
        The render; its alpha is transparent where nothing was drawn.
    background : {"white", "transparent"}
        ``"white"`` composites the image onto white (an opaque RGB PNG, for print);
        ``"transparent"`` keeps the alpha channel.
    legend : the lines of the 3D view's legend (``app.legend.legend_lines``)
        Drawn in the bottom-left corner as the page shows them over the view: the render
        holds the 3D view alone, and the legend is page text.
    """
    if background not in BACKGROUNDS:
        raise ValueError(f"background must be one of {BACKGROUNDS} (got {background!r})")
    img = np.asarray(rgba)
    if img.ndim != 3 or img.shape[2] not in (3, 4) or img.dtype != np.uint8:
        raise ValueError(f"a render must be an (H, W, 3 or 4) uint8 array (got shape "
                         f"{img.shape}, dtype {img.dtype})")
    if img.shape[2] == 3:
        out = Image.fromarray(img, "RGB")
    elif background == "transparent":
        out = Image.fromarray(img, "RGBA")
    else:  # onto white, in integers: rgb·a/255 + 255·(1 − a/255), rounded (2 bytes a value)
        alpha = img[..., 3:4].astype(np.uint16)
        rgb = img[..., :3] * alpha
        rgb += 255 * (255 - alpha) + 127
        rgb //= 255
        out = Image.fromarray(rgb.astype(np.uint8), "RGB")
    if legend:
        draw_legend(out, legend)
    buf = io.BytesIO()
    out.save(buf, format="PNG", optimize=False)
    return buf.getvalue()


def draw_legend(img: Image.Image, lines: Sequence[Line]) -> None:
    """Draw the legend's ``lines`` in the bottom-left corner of ``img``, sized for its height
    as the page's legend is for a laptop's view (``app.legend.BOX`` per 768 px): a white box,
    a swatch per colour, the text in DejaVu Sans (matplotlib's own font, offline)."""
    from matplotlib import font_manager

    k = img.height / 768
    text_px, line_k, pad_px, margin_px = BOX[False]
    px = max(11, round(text_px * k))
    font = ImageFont.truetype(font_manager.findfont("DejaVu Sans"), px)
    line, pad, margin = round(line_k * px), round(pad_px * k), round(margin_px * k)
    sw = round(0.8 * px)
    draw = ImageDraw.Draw(img)
    widths = [len(colors) * (sw + round(0.2 * px)) + round(0.25 * px) + draw.textlength(text, font)
              for text, colors in lines]
    box_w, box_h = round(max(widths)) + 2 * round(PAD_X * k), len(lines) * line + 2 * pad
    x0, y1 = margin, img.height - margin
    fill = (255, 255, 255, 255) if img.mode == "RGBA" else (255, 255, 255)
    draw.rounded_rectangle((x0, y1 - box_h, x0 + box_w, y1), radius=round(RADIUS * k), fill=fill,
                           outline=(200, 200, 200))
    for row, (text, colors) in enumerate(lines):
        x, y = x0 + round(PAD_X * k), y1 - box_h + pad + row * line
        for c in colors:
            top = y + (line - sw) // 2
            draw.rounded_rectangle((x, top, x + sw, top + sw), radius=max(1, round(2 * k)),
                                   fill=tuple(c))
            x += sw + round(0.2 * px)
        draw.text((x + round(0.25 * px), y + line / 2), text, font=font, fill=(0, 0, 0),
                  anchor="lm")


def state_link(base_url: str, state: LabState) -> str:
    """A link that reopens the app in ``state``: ``base_url`` with ``?state=...``."""
    parts = urlsplit(base_url)
    root = f"{parts.scheme}://{parts.netloc}{parts.path or '/'}"
    return f"{root}?{state.to_query()}"


def state_from_text(text: str) -> LabState:
    """A state from what a user pastes: a state link, its ``?state=...`` query, or state JSON.

    Raises ``ValueError`` naming the problem.
    """
    text = text.strip()
    if not text:
        raise ValueError("nothing to load: paste a state link or the JSON of a state file")
    if text.startswith("{"):
        return LabState.from_json(text)
    query = urlsplit(text).query if "://" in text else text.partition("?")[2] or text
    return LabState.from_query(query)
