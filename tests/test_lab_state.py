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


# --- the arm a state carries -----------------------------------------------------------------

def test_a_state_without_an_arm_is_the_seeds_rpr() -> None:
    from rpr_core import Arm, RPRParams

    old = '{"format": "rpr-lab-state", "version": 1, "q": [0.1, 0.2, 0.3], "params": {"m1": 3}}'
    s = LabState.from_json(old)
    assert s.arm.rpr == RPRParams(m1=3.0) == s.params
    assert s.arm == Arm.from_rpr(RPRParams(m1=3.0))
    assert "arm" not in s.to_dict()  # the seed's arm is written as its params, as before


@pytest.mark.parametrize("name", ["planar-rr", "planar-rrr", "cartesian-ppp", "cylindrical-rpp",
                                  "scara"])
def test_a_preset_arm_round_trips_by_name(name: str) -> None:
    from rpr_core import Arm

    arm = Arm.preset(name)
    s = LabState(arm=arm)
    assert len(s.q) == len(s.qd) == len(s.qdd) == arm.n
    for q, lim in zip(s.q, arm.limits or ()):  # the home pose lies in every stroke
        assert lim is None or lim[0] <= q <= lim[1]
    assert s.to_dict()["arm"] == name and "params" not in s.to_dict()
    assert LabState.from_json(s.to_json()) == s
    assert LabState.from_query(s.to_query()) == s


def test_an_edited_arm_is_written_whole() -> None:
    from rpr_core import Arm

    arm = Arm.preset("planar-rr").replace(name="my-elbow")
    s = LabState(arm=arm, q=(0.3, -0.2), qd=(1.0, 0.5))
    assert s.to_dict()["arm"] == arm.to_dict()
    back = LabState.from_json(s.to_json())
    assert back == s and back.arm == arm and back.q == (0.3, -0.2)


def test_changing_the_arm_starts_at_home_and_params_keep_the_seeds_arm() -> None:
    from rpr_core import Arm, RPRParams

    s = LabState(q=(0.5, 0.1, -0.3))
    rr = s.replace(arm=Arm.preset("planar-rr"))
    assert rr.q == (0.0, 0.0) and rr.arm.name == "planar-rr"
    back = rr.replace(arm=Arm.from_rpr(RPRParams(m2=2.0)))
    assert back.params == RPRParams(m2=2.0) and back.arm.rpr == back.params
    heavier = s.replace(params=RPRParams(m1=5.0))
    assert heavier.arm.rpr == RPRParams(m1=5.0) and heavier.q == s.q


def test_another_arm_has_the_default_params_and_reads_back_equal() -> None:
    """Another arm's parameters are its DH table: a state that had the seed's arm with other
    parameters (a DH edit keeps the state) has ``RPRParams()``, which its file leaves out. The
    fuzz test found such a state that did not read back equal."""
    from rpr_core import Arm, RPRParams

    edited = Arm.preset("rpr").to_dict()
    edited["joints"][0]["a"] = 0.05  # no longer the seed's RPR, still called "rpr"
    other = Arm.from_dict(edited)
    assert other.rpr is None and other.name == "rpr"
    s = LabState(params=RPRParams(m1=0.35, I2z=5e-324), q=(0.1, 0.2, 0.3)).replace(arm=other)
    assert s.params == RPRParams()
    assert LabState.from_dict(s.to_dict()) == s
    assert LabState(arm=other, params=RPRParams(m1=9.0)).params == RPRParams()


@pytest.mark.parametrize(("text", "message"), [
    ('{"arm": "no-such-arm"}', "arm: unknown preset 'no-such-arm'"),
    ('{"arm": {"joints": [{"type": "X"}], "links": [{"mass": 1}]}}', "arm: joints[0].type"),
    ('{"arm": {"joints": [{"type": "R", "a": 1}], "links": [{"mass": -1}]}}', "arm: links[0].mass"),
    ('{"arm": "planar-rr", "q": [0, 0, 0]}', "q must be a list of 2 numbers"),
    ('{"arm": "planar-rr", "qd": [0, true]}', "qd must hold 2 finite numbers"),
    ('{"arm": 5}', "arm: an arm description must be a mapping"),
    ('{"arm": "<b>x</b>"}', "arm: unknown preset '<b>x</b>'"),
])
def test_a_bad_arm_is_refused_naming_the_field(text: str, message: str) -> None:
    assert message in _message(text)


def test_a_prismatic_joint_outside_its_stroke_is_refused() -> None:
    from rpr_core import Arm

    arm = Arm.preset("cartesian-ppp")
    lo, hi = next(lim for lim in arm.limits if lim is not None)
    i = next(i for i, lim in enumerate(arm.limits) if lim is not None)
    q = [0.0] * arm.n
    q[i] = hi + 1.0
    with pytest.raises(ValueError, match=rf"q\[{i}\] = .* is outside the stroke"):
        LabState(arm=arm, q=tuple(q))
