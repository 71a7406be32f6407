"""rpr_core/lab_state.py: a LabState from JSON, a link or a file refuses bad input with one clear
message."""

from __future__ import annotations

import json
import math

import pytest

from rpr_core._excerpt import EXCERPT_CHARS
from rpr_core.lab_state import Camera, LabState

HUGE = "1" + "0" * 400  # a JSON integer too large for a float
LONG = "<svg><script>window.__pwned=1</script></svg>" + "x" * 100_000


def _message(text: str) -> str:
    with pytest.raises(ValueError) as info:
        LabState.from_json(text)
    return str(info.value)


def test_round_trip() -> None:
    s = LabState(q=(0.5, 0.1, -0.3), qd=(1.0, 0.0, 2.0),
                 camera=Camera(position=(1.0, 2.0, 3.0), look_at=(0.0, 0.0, 0.0)))
    assert LabState.from_json(s.to_json()) == s
    assert LabState.from_query(s.to_query()) == s


@pytest.mark.parametrize(("text", "message"), [
    (f'{{"q": [{HUGE}, 0, 0]}}', "q must hold 3 finite numbers"),
    (f'{{"qd": [0, -{HUGE}, 0]}}', "qd must hold 3 finite numbers"),
    (f'{{"qdd": [0, 0, {HUGE}]}}', "qdd must hold 3 finite numbers"),
    ('{"q": [1e400, 0, 0]}', "q must hold 3 finite numbers"),  # same message as inf
    (f'{{"camera": {{"position": [{HUGE}, 0, 0], "look_at": [0, 0, 0]}}}}',
     "camera.position must hold 3 finite numbers"),
    (f'{{"camera": {{"position": [1, 1, 1], "look_at": [0, 0, 0], "up": [0, {HUGE}, 0]}}}}',
     "camera.up must hold 3 finite numbers"),
    (f'{{"params": {{"m1": {HUGE}}}}}', "params: m1 is too large"),
    (f'{{"version": {HUGE}}}', "unsupported state version"),
    (f'{{"view": {{"presentation": {HUGE}}}}}', "view option presentation must be a bool"),
    ('{"q": [1' + "0" * 5000 + ', 0, 0]}', "not valid JSON: a number has too many digits"),
    ("[" * 100_000 + "]" * 100_000, "not valid JSON: nested too deeply"),
])
def test_huge_numbers_and_deep_nesting_are_value_errors(text: str, message: str) -> None:
    msg = _message(text)
    assert message in msg
    assert len(msg) < 200, msg  # an excerpt of the value, never the value


def test_huge_int_is_refused_like_infinity() -> None:
    with pytest.raises(ValueError, match="q must hold 3 finite numbers"):
        LabState(q=(10 ** 400, 0.0, 0.0))
    with pytest.raises(ValueError, match="q must hold 3 finite numbers"):
        LabState(q=(math.inf, 0.0, 0.0))


@pytest.mark.parametrize("where", ["theme", "unknown_view", "unknown_state", "unknown_camera",
                                   "format", "q", "camera"])
def test_messages_quote_a_short_excerpt(where: str) -> None:
    data = {
        "theme": {"view": {"theme": LONG}},
        "unknown_view": {"view": {LONG: True}},
        "unknown_state": {LONG: 1},
        "unknown_camera": {"camera": {"position": [1, 1, 1], "look_at": [0, 0, 0], LONG: 1}},
        "format": {"format": LONG},
        "q": {"q": [LONG, 0, 0]},
        "camera": {"camera": {"position": LONG, "look_at": [0, 0, 0]}},
    }[where]
    msg = _message(json.dumps(data))
    assert "<svg><script>window.__pw" in msg  # the excerpt starts like the value...
    assert "x" * EXCERPT_CHARS not in msg and len(msg) < 300, msg  # ...and is short
    assert " characters)" in msg  # it says how long the value was


def test_many_unknown_fields_are_named_up_to_five() -> None:
    msg = _message(json.dumps({f"f{i}": 1 for i in range(100)}))
    assert msg.startswith("unknown state field(s): 'f0', 'f1', 'f10'")
    assert msg.endswith("and 95 more")


def test_the_excerpt_is_the_shared_one() -> None:
    msg = _message(json.dumps({"view": {"theme": LONG}}))
    quoted = msg.split("(got ", 1)[1]
    assert quoted.startswith(repr(LONG)[: EXCERPT_CHARS - 1] + "…")


def test_bad_links() -> None:
    with pytest.raises(ValueError, match="no state= parameter"):
        LabState.from_query("theme=dark")
    with pytest.raises(ValueError, match="not valid JSON"):
        LabState.from_query("state=%7B")
    with pytest.raises(ValueError, match="q must hold 3 finite numbers"):
        LabState.from_query("state=" + json.dumps({"q": [int(HUGE), 0, 0]}))
