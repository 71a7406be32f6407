"""One visual language for the app, the lessons and the exported figures (docs/design.md).

Colours are RGB tuples of ints 0-255; ``hex_color`` gives the CSS / matplotlib form.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["ARM_LINK_COLORS", "ARM_LINK_COLOR_NAMES", "ASSET_FILES", "LINK_COLORS",
           "LINK_COLOR_NAMES", "MATH_FONT_URL", "VECTOR_COLORS",
           "SIG_DIGITS", "hex_color"]

# The math font every machine shows (Latin Modern Math, app/assets, with its licence), served by
# the lab's own HTTP server from the page's origin (app.viser_compat.start_viser): path -> file.
ASSETS = Path(__file__).resolve().parent / "assets"
# Relative, so that it resolves against the page (also behind a proxy that adds a path prefix).
MATH_FONT_URL = "rpr-assets/latinmodern-math.otf"
ASSET_FILES = {"/" + MATH_FONT_URL: ASSETS / "latinmodern-math.otf"}

# One colour per link, used for the link in 3D, its labels in the panels and in figures.
LINK_COLORS: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180),  # link 1: blue
    (230, 126, 34),  # link 2: orange
    (44, 160, 44),  # link 3: green
)
# Their names, for text that names a link by its colour ("link 1 (blue)"): colour alone must
# never be the only way to tell the links apart (WCAG 1.4.1).
LINK_COLOR_NAMES: tuple[str, ...] = ("blue", "orange", "green")
# Any arm's links (up to 4): the seed's three colours, then link 4's, each with its name.
ARM_LINK_COLORS: tuple[tuple[int, int, int], ...] = (*LINK_COLORS, (140, 86, 75))
ARM_LINK_COLOR_NAMES: tuple[str, ...] = (*LINK_COLOR_NAMES, "brown")

# One colour per kind of vector.
VECTOR_COLORS: dict[str, tuple[int, int, int]] = {
    "force": (214, 39, 40),  # red
    "moment": (148, 103, 189),  # purple
    "gravity": (90, 90, 90),  # grey
    "velocity": (23, 190, 207),  # cyan
    "acceleration": (227, 119, 194),  # pink
}

# The squares of the 3D view's graph paper (the "Show in 3D" option) [m].
GRID_CELL = 0.5

# Significant digits of every number shown.
SIG_DIGITS = 4


def hex_color(rgb: tuple[int, int, int]) -> str:
    """``(31, 119, 180)`` → ``"#1f77b4"``."""
    return "#{:02x}{:02x}{:02x}".format(*rgb)
