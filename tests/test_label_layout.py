"""app/label_layout.py: labels moved clear of each other on the screen."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from app.label_layout import CHAR_EM, LINE_EM, SHIFTS, Label, label_box, lay_out

EM = 13.8  # a force label's size [CSS px]
FREE = (0.0, 0.0, 390.0, 200.0)  # an iPhone 13's free view [CSS px]


def _overlap(a: np.ndarray, b: np.ndarray) -> bool:
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _area(a: np.ndarray, others: list[np.ndarray]) -> float:
    """How much of box ``a`` the boxes ``others`` cover, summed [px²]."""
    return sum(max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
               * max(0.0, min(a[3], b[3]) - max(a[1], b[1])) for b in others)


def _final(labels: list[Label], moves: list[tuple[float, float]]) -> list[np.ndarray]:
    return [label_box(lab) + [dx, dy, dx, dy] for lab, (dx, dy) in zip(labels, moves)]


@pytest.mark.parametrize(("anchor", "corner"), [
    ("center-left", (0.0, 0.5)), ("center-right", (1.0, 0.5)), ("top-center", (0.5, 0.0)),
    ("bottom-left", (0.0, 1.0)), ("center-center", (0.5, 0.5))])
def test_the_anchor_point_is_where_viser_puts_it_on_the_box(anchor, corner):
    lab = Label((100.0, 50.0), anchor, "f₁ 44.1 N", EM, movable=True)
    left, top, right, bottom = label_box(lab)
    assert right - left == pytest.approx(9 * CHAR_EM * EM)
    assert bottom - top == pytest.approx(LINE_EM * EM)
    assert left + corner[0] * (right - left) == pytest.approx(100.0)
    assert top + corner[1] * (bottom - top) == pytest.approx(50.0)  # y down


def test_the_moves_are_tried_nearest_first():
    d = np.hypot(SHIFTS[:, 0], SHIFTS[:, 1])
    assert tuple(SHIFTS[0]) == (0.0, 0.0)
    assert np.all(np.diff(d) >= 0)
    assert tuple(SHIFTS[1]) == (0.0, -0.5)  # up first: the text stays beside its arrow's tip
    assert np.abs(SHIFTS[:, 0]).max() == 5.0 and np.abs(SHIFTS[:, 1]).max() == 4.0


def test_a_label_on_another_moves_by_one_line_up_and_a_clear_one_stays():
    a = Label((100.0, 100.0), "center-left", "f₁ 44.1 N", EM, movable=True)
    b = Label((105.0, 98.0), "center-left", "τ₃ +1.96 N·m", EM, movable=True)
    far = Label((300.0, 20.0), "center-left", "g", EM, movable=True)
    moves = lay_out([a, b, far], FREE)
    assert moves[0] == (0.0, 0.0) and moves[2] == (0.0, 0.0)
    # b's box starts 2 px higher than a's: one line up clears it, half a line does not.
    assert moves[1] == (0.0, pytest.approx(-LINE_EM * EM))
    boxes = _final([a, b, far], moves)
    assert not _overlap(boxes[0], boxes[1])


def test_fixed_labels_stay_and_are_placed_first():
    moving = Label((100.0, 100.0), "center-left", "f₃ 9.81 N", EM, movable=True)
    fixed = Label((101.0, 100.0), "bottom-left", "c₃", EM * 0.9 / 1.15, movable=False)
    on_fixed = Label((102.0, 100.0), "top-right", "3", EM, movable=False)
    moves = lay_out([moving, fixed, on_fixed], FREE)
    assert moves[1] == moves[2] == (0.0, 0.0)  # fixed, even on each other
    boxes = _final([moving, fixed, on_fixed], moves)
    assert moves[0] != (0.0, 0.0)
    assert not _overlap(boxes[0], boxes[1]) and not _overlap(boxes[0], boxes[2])


def test_a_label_is_not_moved_out_of_the_free_view():
    top = Label((50.0, 8.0), "center-left", "f₁ 44.1 N", EM, movable=False)
    below = Label((50.0, 10.0), "center-left", "f₂ 24.5 N", EM, movable=True)
    dx, dy = lay_out([top, below], FREE)[1]
    box = label_box(below) + [dx, dy, dx, dy]
    assert dy > 0  # down, since up leaves the view
    assert box[1] >= FREE[1] and box[3] <= FREE[3] and box[0] >= FREE[0]


def test_with_no_clear_spot_a_label_goes_where_it_is_least_covered():
    # Fixed rows with a gap of half a line between them: no spot is clear, and the label ends
    # on a gap, the least covered, from the middle of a row.
    wall = [Label((0.0, y), "top-left", "x" * 60, EM, movable=False)
            for y in np.arange(0.0, 200.0, 1.5 * LINE_EM * EM)]
    lost = Label((100.0, float(wall[3].xy[1] + 0.5 * LINE_EM * EM)), "center-left",
                 "f₁ 44.1 N", EM, movable=True)
    dx, dy = lay_out([*wall, lost], FREE)[-1]
    walls = [label_box(w) for w in wall]
    before, after = label_box(lost), label_box(lost) + [dx, dy, dx, dy]
    assert _area(after, walls) < _area(before, walls)
    assert _area(after, walls) == pytest.approx(0.5 * LINE_EM * EM * (after[2] - after[0]))
    # Everywhere covered alike: it stays.
    full = Label((0.0, 0.0), "top-left", "x" * 200, 40.0, movable=False)
    inside = Label((100.0, 20.0 * LINE_EM), "center-left", "f₁ 44.1 N", EM, movable=True)
    assert lay_out([full, inside], (0.0, 0.0, 390.0, 40.0 * LINE_EM))[-1] == (0.0, 0.0)


def test_empty_and_unprojectable_labels_take_no_room():
    hidden = Label((100.0, 100.0), "center-left", "", EM, movable=False)
    behind = Label((math.nan, math.nan), "center-left", "τ₁ +0 N·m", EM, movable=True)
    shown = Label((100.0, 100.0), "center-left", "f₁ 44.1 N", EM, movable=True)
    assert lay_out([hidden, behind, shown], FREE) == [(0.0, 0.0)] * 3


label = st.builds(
    Label,
    st.tuples(st.floats(0, 390), st.floats(0, 200)),
    st.sampled_from(["center-left", "center-right", "top-center", "bottom-left",
                     "center-center", "top-right"]),
    st.text("f₁τ₂ +0.9N·m", min_size=1, max_size=14),
    st.floats(9.0, 30.0),
    st.booleans())


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.lists(label, max_size=18))
def test_a_movable_label_ends_clear_of_those_placed_before_it_or_stays(labels):
    """Fixed labels are placed first, then the movable ones in order; each movable one ends
    clear of every label placed before it, inside the free view, by one of the steps, unless
    no step clears it: then, if it moved, inside and less covered than where it was."""
    moves = lay_out(labels, FREE)
    boxes = _final(labels, moves)
    order = ([i for i, lab in enumerate(labels) if not lab.movable]
             + [i for i, lab in enumerate(labels) if lab.movable])
    for k, i in enumerate(order):
        lab, move = labels[i], moves[i]
        if not lab.movable:
            assert move == (0.0, 0.0)
            continue
        before = [boxes[j] for j in order[:k]]
        left, top, right, bottom = boxes[i]
        inside = left >= FREE[0] and top >= FREE[1] and right <= FREE[2] and bottom <= FREE[3]
        clear = inside and not any(_overlap(boxes[i], b) for b in before)
        if not clear and move != (0.0, 0.0):  # less covered, or back inside the free view
            was = label_box(lab)
            was_inside = (was[0] >= FREE[0] and was[1] >= FREE[1] and was[2] <= FREE[2]
                          and was[3] <= FREE[3])
            assert inside
            assert not was_inside or _area(boxes[i], before) < _area(was, before)
        if move != (0.0, 0.0):
            assert any(np.allclose(move, s * LINE_EM * lab.em) for s in SHIFTS)
