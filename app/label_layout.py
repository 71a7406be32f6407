"""3D labels that do not cover each other: a greedy layout in the tab's screen space.

The scene's labels keep a fixed size in CSS pixels whatever the zoom, so on a small view (a
phone) the arm shrinks under them and labels that sit apart on a laptop cover each other: at the
default state on an iPhone 13, "f₁ 44.1 N" lay on "τ₃ +1.96 N·m" and "f₃ 9.81 N" on "c₃".
``lay_out`` takes each label where the camera shows it (``app.scene.project``) and moves the
labels that may move (the arrows' values) by the smallest step on the screen, in half label
heights, that clears every label placed before them and keeps them in the free part of the
view. Labels fixed in a link (COMs, frame numbers) stay where they are and are placed first.

Pure and 2D: screen positions in, moves in CSS px out; the scene turns the moves into metres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

__all__ = ["CHAR_EM", "LINE_EM", "SHIFTS", "Label", "label_box", "lay_out"]

CHAR_EM = 0.56  # mean advance of a label's character [em]: "τ₃ +1.96 N·m" is 6.5 px a
# character at 13.8 px in viser 1.1.1's label font, 0.47 em, plus a margin
LINE_EM = 1.3  # height of a label's box [em]
# The moves tried (right, down), in label heights: every half height within 5 across and 4 up or
# down, nearest first (up before down, left before right). A label only goes far when the near
# spots are taken: a SCARA's values near its tool on a phone.
SHIFTS = np.array(sorted(((x / 2, y / 2) for x in range(-10, 11) for y in range(-8, 9)),
                         key=lambda m: (math.hypot(*m), m[1], m[0])))
_STEPS = np.tile(SHIFTS, 2)  # as moves of a box: (dx, dy, dx, dy) per row
NEAR = 49  # the steps within 2 label heights, tried first


@dataclass(frozen=True)
class Label:
    """A label as the layout sees it.

    ``xy`` is where its anchor point is on the screen [CSS px, x right, y down], ``anchor``
    viser's "vertical-horizontal" (e.g. "center-left": the point is at the middle of the text's
    left edge), ``em`` its font size [CSS px]. A label with empty ``text`` takes no room.
    """

    xy: tuple[float, float]
    anchor: str
    text: str
    em: float
    movable: bool


def label_box(lab: Label) -> np.ndarray:
    """(left, top, right, bottom) [CSS px, y down] that ``lab``'s text covers."""
    vertical, horizontal = lab.anchor.split("-")
    w, h = CHAR_EM * lab.em * len(lab.text), LINE_EM * lab.em
    left = lab.xy[0] - {"left": 0.0, "center": w / 2, "right": w}[horizontal]
    top = lab.xy[1] - {"top": 0.0, "center": h / 2, "bottom": h}[vertical]
    return np.array([left, top, left + w, top + h])


def _covered(boxes: np.ndarray, placed: np.ndarray,
             free: tuple[float, float, float, float]) -> np.ndarray:
    """How much of each of ``boxes`` (n, 4) the boxes ``placed`` (k, 4) cover [CSS px²],
    summed; infinite for a box not inside ``free``."""
    left, top, right, bottom = free
    inside = ((boxes[:, 0] >= left) & (boxes[:, 1] >= top)
              & (boxes[:, 2] <= right) & (boxes[:, 3] <= bottom))
    p, b = placed[None], boxes[:, None]  # (1, k, 4) against (n, 1, 4)
    w = np.minimum(b[..., 2], p[..., 2]) - np.maximum(b[..., 0], p[..., 0])
    h = np.minimum(b[..., 3], p[..., 3]) - np.maximum(b[..., 1], p[..., 1])
    area = (np.maximum(w, 0.0) * np.maximum(h, 0.0)).sum(axis=1)
    return np.where(inside, area, np.inf)


def _is_clear(box: np.ndarray, placed: np.ndarray,
              free: tuple[float, float, float, float]) -> bool:
    """Whether ``box`` lies inside ``free`` and off every box of ``placed`` (one box: a loop
    in Python is quicker than numpy's set-up)."""
    left, top, right, bottom = box.tolist()
    if left < free[0] or top < free[1] or right > free[2] or bottom > free[3]:
        return False
    return not any(left < p[2] and p[0] < right and top < p[3] and p[1] < bottom
                   for p in placed.tolist())


def lay_out(labels: Sequence[Label], free: tuple[float, float, float, float]
            ) -> list[tuple[float, float]]:
    """The move (right, down) [CSS px] of each label: for a movable one the first of
    ``SHIFTS`` that keeps it inside ``free`` (left, top, right, bottom) and clears the labels
    placed before it (the fixed ones first, then the movable ones in order) or, if none does,
    the first that leaves the least of it covered, if that is less than where it is; (0, 0)
    for a fixed label and one without text or off the screen."""
    moves = [(0.0, 0.0)] * len(labels)
    placed, k = np.empty((len(labels), 4)), 0  # the boxes placed so far: placed[:k]
    order = [i for i, lab in enumerate(labels) if not lab.movable]
    order += [i for i, lab in enumerate(labels) if lab.movable]
    for i in order:
        lab = labels[i]
        if not lab.text or not all(map(math.isfinite, lab.xy)):
            continue
        box = label_box(lab)
        if lab.movable and not _is_clear(box, placed[:k], free):
            steps = _STEPS * (LINE_EM * lab.em)
            near = _covered(box + steps[:NEAR], placed[:k], free)  # most labels clear here
            covered = near if (near == 0).any() else np.concatenate(
                [near, _covered(box + steps[NEAR:], placed[:k], free)])
            best = int(np.argmin(covered))  # the first of the least covered (0: stay)
            if covered[best] < covered[0]:
                moves[i] = (float(steps[best, 0]), float(steps[best, 1]))
                box = box + steps[best]
        placed[k], k = box, k + 1
    return moves
