"""The pure parts of the app's Lessons panel (app/panels/lessons.py): stored progress, typed
answers, and agreement of the lesson format's names with the app's."""

from __future__ import annotations

import pytest

from app.panels.lessons import Progress, parse_answer, render
from app.state import VIEW_DEFAULTS
from lessons.lesson import PANELS


def test_progress_round_trip() -> None:
    p = Progress(current="03-inertia-matrix", steps={"03-inertia-matrix": 4, "01-arm": 0},
                 done={"03-inertia-matrix": {0, 1, 3}})
    back = Progress.from_json(p.to_json())
    assert back == p


@pytest.mark.parametrize("stored", [None, "", "not json", "[1, 2]", '{"current": 5}',
                                    '{"steps": {"a": "x"}}', '{"done": {"a": 3}}'])
def test_malformed_progress_is_empty(stored: str | None) -> None:
    assert Progress.from_json(stored) == Progress()


@pytest.mark.parametrize(("text", "value"), [("2.5", 2.5), (" −1,25 ", -1.25), ("1e-3", 1e-3),
                                             ("-0", 0.0)])
def test_parse_answer(text: str, value: float) -> None:
    assert parse_answer(text) == value


@pytest.mark.parametrize("text", ["two", "", "nan", "inf", "1.2.3"])
def test_parse_answer_rejects(text: str) -> None:
    with pytest.raises(ValueError):
        parse_answer(text)


def test_panel_names_match_the_app() -> None:
    session = pytest.importorskip("app.session")
    assert tuple(session.PANEL_NAMES) == PANELS
    assert "show_forces" in VIEW_DEFAULTS


def test_render_shows_math_errors_inline() -> None:
    assert "<math" in render("t", "$x^2$")
    assert 'class="msg"' in render("t", "$\\begin{bmatrix} a$")


def test_render_inline_drops_the_paragraph() -> None:
    from app.panels.lessons import render_inline

    out = render_inline("t", "Make $d_{12}$ vanish")
    assert out.startswith("Make <math") and "<p>" not in out
    assert render_inline("t", "two\n\nparagraphs").count("<p>") == 2
