"""rpr_core.arm: the description (validation, JSON, presets, key) and the RPR delegation.

The dynamics against Pinocchio and the textbook properties are in tests/test_arm_pinocchio.py.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
from importlib import resources

import numpy as np
import pytest

from rpr_core import (
    RPRParams,
    christoffel_symbols,
    com_positions,
    coriolis_matrix,
    energy,
    forward_dynamics,
    frame_transforms,
    gravity_vector,
    inertia_matrix,
    inertia_matrix_dot,
    inverse_dynamics,
    joint_positions,
    newton_euler,
)
from rpr_core._arm_rnea import snapped_cos_sin
from rpr_core.arm import Arm, Joint, Link

ROD = [[0.0, 0.0, 0.0], [0.0, 0.02, 0.0], [0.0, 0.0, 0.02]]


def _rr() -> dict:
    return {
        "name": "two",
        "joints": [{"type": "R", "a": 0.5, "alpha": 0.0, "d": 0.0, "theta": 0.0},
                   {"type": "P", "a": 0.0, "alpha": 0.0, "d": 0.1, "theta": 0.0}],
        "links": [{"mass": 1.0, "com": [-0.25, 0.0, 0.0], "inertia": ROD},
                  {"mass": 0.5, "com": [0.0, 0.0, -0.1], "inertia": ROD}],
        "gravity": [0.0, -9.81, 0.0],
        "limits": [None, [0.0, 0.4]],
        "source": "a test arm",
    }


def _with(path: tuple, value) -> dict:
    d = _rr()
    target = d
    for p in path[:-1]:
        target = target[p]
    target[path[-1]] = value
    return d


BAD = [
    (("joints", 1, "type"), "X", r"joints\[1\]\.type must be 'R' or 'P'"),
    (("joints", 0, "a"), float("nan"), r"joints\[0\]\.a must be finite"),
    (("joints", 0, "alpha"), float("inf"), r"joints\[0\]\.alpha must be finite"),
    (("joints", 0, "d"), "1", r"joints\[0\]\.d must be a real number"),
    (("joints", 0, "theta"), True, r"joints\[0\]\.theta must be a real number"),
    (("joints", 0, "a"), 1e6, r"joints\[0\]\.a must be within"),
    (("joints", 0, "spin"), 1.0, r"joints\[0\] has unknown key"),
    (("links", 0, "mass"), -1.0, r"links\[0\]\.mass must be > 0"),
    (("links", 1, "mass"), 0.0, r"links\[1\]\.mass must be > 0"),
    (("links", 0, "mass"), 1e9, r"links\[0\]\.mass must be within"),
    (("links", 0, "com"), [0.0, 0.0], r"links\[0\]\.com must be a list of 3"),
    (("links", 0, "com"), [0.0, float("nan"), 0.0], r"links\[0\]\.com must hold 3 finite"),
    (("links", 1, "inertia"), [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
     r"links\[1\]\.inertia must be symmetric positive semi-definite"),
    (("links", 1, "inertia"), [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, 1.0]],
     r"links\[1\]\.inertia must be symmetric positive semi-definite"),
    (("links", 1, "inertia"), [[1.0, 0.0], [0.0, 1.0]], r"links\[1\]\.inertia"),
    (("links", 0, "colour"), "red", r"links\[0\] has unknown key"),
    (("gravity",), [0.0, 1e9, 0.0], r"gravity must be within"),
    (("gravity",), [0.0, -9.81], r"gravity must be a list of 3"),
    (("limits",), [[0.0, 1.0], None], r"limits\[0\]: only a prismatic joint may have limits"),
    (("limits",), [None, [0.4, 0.0]], r"limits\[1\] must have lo < hi"),
    (("limits",), [None, [0.0, float("inf")]], r"limits\[1\]\[1\] must be finite"),
    (("limits",), [None], r"limits must have one entry per joint"),
    (("name",), 3, r"name must be a string"),
    (("name",), "", r"name must not be empty"),
    (("source",), ["x"], r"source must be a string"),
    (("source",), "x" * 1000, r"source must be at most"),
    (("colour",), "red", r"unknown key\(s\) in the arm description: 'colour'"),
]


@pytest.mark.parametrize(("path", "value", "message"), BAD,
                         ids=[".".join(map(str, b[0])) + f"={b[1]!r}"[:30] for b in BAD])
def test_every_bad_field_is_refused_by_name(path, value, message):
    with pytest.raises(ValueError, match=message):
        Arm.from_dict(_with(path, value))


def test_the_good_description_is_accepted():
    """The refusals above come from the changed field, not from the base description."""
    arm = Arm.from_dict(_rr())
    assert arm.types == "RP" and arm.n == 2


def test_joint_and_link_counts():
    d = _rr()
    d["joints"] = d["joints"] * 3  # 6 joints
    with pytest.raises(ValueError, match=r"at most 4 joints \(got 6\)"):
        Arm.from_dict(d)
    d = _rr()
    d["links"] = d["links"][:1]
    with pytest.raises(ValueError, match=r"links must have one entry per joint \(got 1 for 2"):
        Arm.from_dict(d)
    d = _rr()
    d["joints"] = []
    with pytest.raises(ValueError, match="at least 1"):
        Arm.from_dict(d)
    with pytest.raises(ValueError, match="lacks joints"):
        Arm.from_dict({"links": []})


def test_a_joint_that_moves_nothing_is_refused():
    """A last revolute joint whose link has its COM on the axis and no inertia about it."""
    d = _rr()
    d["joints"][1] = {"type": "R", "a": 0.0, "alpha": 0.0, "d": 0.0, "theta": 0.0}
    d["limits"] = None
    d["links"][1] = {"mass": 1.0, "com": [0.0, 0.0, 0.3],
                     "inertia": [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]]}
    with pytest.raises(ValueError, match=r"singular at q = 0.*joints\[1\]"):
        Arm.from_dict(d)
    d["links"][1]["inertia"][2][2] = 1e-3  # an inertia about the axis: accepted
    Arm.from_dict(d)


def test_joint_and_link_objects_validate_themselves():
    with pytest.raises(ValueError, match="joint.type"):
        Joint("Q")
    with pytest.raises(ValueError, match="link.mass must be > 0"):
        Link(-1.0)
    arm = Arm.from_dh(joints=[Joint("R", a=1.0)], links=[Link(1.0, (-0.5, 0.0, 0.0), ROD)])
    assert arm.joints[0].a == 1.0 and arm.limits == (None,)


def test_json_round_trip_and_dict_round_trip(tmp_path):
    for name in Arm.presets():
        arm = Arm.preset(name)
        path = tmp_path / f"{name}.json"
        path.write_text(arm.to_json())
        again = Arm.from_json(path)
        assert again == arm and again.key == arm.key
        assert Arm.from_dict(json.loads(arm.to_json())).to_dict() == arm.to_dict()


def test_from_json_explains_bad_files(tmp_path):
    with pytest.raises(ValueError, match="cannot read arm file"):
        Arm.from_json(tmp_path / "missing.json")
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ValueError, match="not valid JSON"):
        Arm.from_json(bad)


def test_presets_list_rpr_first_and_each_has_a_source():
    names = Arm.presets()
    assert names[0] == "rpr"
    assert {"planar-rr", "planar-rrr", "cartesian-ppp", "cylindrical-rpp", "scara"} <= set(names)
    for name in names:
        arm = Arm.preset(name)
        assert arm.name == name and arm.source
    with pytest.raises(ValueError, match="unknown preset"):
        Arm.preset("nope")


def test_the_rpr_preset_is_the_seeds_arm_and_its_file_agrees():
    arm = Arm.preset("rpr")
    assert arm.rpr == RPRParams()
    shipped = json.loads(resources.files("rpr_core").joinpath("arms", "rpr.json").read_text())
    assert shipped == Arm.from_rpr().to_dict()


def test_key_is_the_hash_of_the_canonical_description():
    arm = Arm.from_dict(_rr())
    text = json.dumps(arm.to_dict(), sort_keys=True, separators=(",", ":"))
    assert arm.key == hashlib.sha256(text.encode()).hexdigest()
    assert Arm.from_dict(_rr()).key == arm.key
    heavier = arm.replace(links=[Link(2.0, (-0.25, 0.0, 0.0), ROD), arm.links[1]])
    assert heavier.key != arm.key and heavier != arm
    assert len({arm, Arm.from_dict(_rr()), heavier}) == 2


def test_replace_validates_and_refuses_unknown_fields():
    arm = Arm.from_dict(_rr())
    assert arm.replace(name="other").name == "other"
    with pytest.raises(ValueError, match="unknown field"):
        arm.replace(colour="red")
    with pytest.raises(ValueError, match="gravity"):
        arm.replace(gravity=[0.0, float("nan"), 0.0])
    assert Arm.from_rpr().replace(name="copy").rpr is None


def test_description_is_not_aliased():
    d = _rr()
    arm = Arm.from_dict(d)
    before = copy.deepcopy(arm.to_dict())
    d["links"][0]["com"][0] = 5.0
    assert arm.to_dict() == before


# ---- the seed's arm -------------------------------------------------------------------------

P = RPRParams(m1=1.7, m2=1.1, m3=0.8, l1=0.45, lc1=0.2, lc3=0.15, l3=0.35, I1z=0.03,
              I2z=0.01, I3z=0.012, g=9.81, q2_min=-0.1, q2_max=0.5)


def _states(n: int = 7, seed: int = 3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    return tuple(rng.uniform(-1.2, 1.2, (n, 3)) for _ in range(3))  # type: ignore[return-value]


def _pairs(arm: Arm, p: RPRParams, q, qd, qdd):
    """(arm's value, rpr_core's value) for every method."""
    T = frame_transforms(q, p)
    yield arm.frame_transforms(q)[..., 1:, :, :], T
    yield arm.joint_positions(q)[..., 1:, :], joint_positions(q, p)
    yield arm.com_positions(q), com_positions(q, p)
    yield arm.inertia_matrix(q), inertia_matrix(q, p)
    yield arm.christoffel_symbols(q), christoffel_symbols(q, p)
    yield arm.coriolis_matrix(q, qd), coriolis_matrix(q, qd, p)
    yield arm.inertia_matrix_dot(q, qd), inertia_matrix_dot(q, qd, p)
    yield arm.gravity_vector(q), gravity_vector(q, p)
    yield np.array(arm.energy(q, qd)), np.array(energy(q, qd, p))
    yield arm.inverse_dynamics(q, qd, qdd), inverse_dynamics(q, qd, qdd, p)
    yield arm.forward_dynamics(q, qd, qdd), forward_dynamics(q, qd, qdd, p)


def test_from_rpr_delegates_with_identical_numbers():
    arm = Arm.from_rpr(P)
    Q, QD, QDD = _states()
    for q, qd, qdd in [(Q, QD, QDD), (Q[0], QD[0], QDD[0])]:
        for got, want in _pairs(arm, P, q, qd, qdd):
            np.testing.assert_array_equal(got, want)
    ne, seed = arm.newton_euler(Q[0], QD[0], QDD[0]), newton_euler(Q[0], QD[0], QDD[0], P)
    for name in ("omega", "alpha", "a_c", "f", "tau", "f_world", "tau_world", "u"):
        np.testing.assert_array_equal(getattr(ne, name), getattr(seed, name))
    D, b = arm.mass_and_bias(Q[0], QD[0])
    np.testing.assert_array_equal(D, inertia_matrix(Q[0], P))
    np.testing.assert_allclose(b, inverse_dynamics(Q[0], QD[0], np.zeros(3), P),
                               rtol=1e-13, atol=1e-13)
    assert np.array_equal(arm.joint_positions(Q[0])[0], np.zeros(3))


def _rel(got: np.ndarray, want: np.ndarray) -> float:
    return float(np.abs(got - want).max() / max(1.0, np.abs(want).max()))


def test_the_generic_kernels_on_the_rpr_description_agree_with_the_seed():
    """From the RPR's DH description the generic path (traced RNEA) is built, not the seed's."""
    seed_arm = Arm.from_rpr(P)
    arm = Arm.from_dict(seed_arm.to_dict())
    assert arm.rpr is None and arm == seed_arm
    Q, QD, QDD = _states(50)
    for q, qd, qdd in [(Q, QD, QDD), (Q[0], QD[0], QDD[0])]:
        for got, want in _pairs(arm, P, q, qd, qdd):
            assert _rel(np.asarray(got), np.asarray(want)) < 1e-12
    ne, seed = arm.newton_euler(Q[1], QD[1], QDD[1]), newton_euler(Q[1], QD[1], QDD[1], P)
    for name in ("omega", "alpha", "a_c", "f", "tau", "f_world", "tau_world", "u"):
        assert _rel(getattr(ne, name), getattr(seed, name)) < 1e-12
    D, b = arm.mass_and_bias(Q[1], QD[1])
    assert _rel(D, inertia_matrix(Q[1], P)) < 1e-12
    assert _rel(b, inverse_dynamics(Q[1], QD[1], np.zeros(3), P)) < 1e-12


# ---- inputs --------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["planar-rr", "rpr"])
def test_bad_states_name_the_argument(name):
    arm = Arm.preset(name)
    n = arm.n
    good = np.zeros(n)
    with pytest.raises(ValueError, match="qd must have shape"):
        arm.inverse_dynamics(good, np.zeros(n + 1), good)
    with pytest.raises(ValueError, match="qdd must be finite"):
        arm.inverse_dynamics(good, good, np.full(n, np.nan))
    with pytest.raises(ValueError, match="tau must be"):
        arm.forward_dynamics(good, good, ["x"] * n)
    with pytest.raises(ValueError, match="q must"):
        arm.inertia_matrix("abc")
    with pytest.raises(ValueError, match="q"):
        arm.mass_and_bias(np.zeros((2, n)), np.zeros((2, n)))


def test_shapes_of_a_batch_and_of_one_state():
    arm = Arm.preset("scara")
    n = arm.n
    Q = np.zeros((2, 5, n))
    assert arm.frame_transforms(Q).shape == (2, 5, n + 1, 4, 4)
    assert arm.joint_positions(Q).shape == (2, 5, n + 1, 3)
    assert arm.com_positions(Q).shape == (2, 5, n, 3)
    assert arm.inertia_matrix(Q).shape == (2, 5, n, n)
    assert arm.christoffel_symbols(Q).shape == (2, 5, n, n, n)
    assert arm.coriolis_matrix(Q, Q).shape == (2, 5, n, n)
    assert arm.inverse_dynamics(Q, Q, Q).shape == (2, 5, n)
    assert arm.inverse_dynamics([0.0] * n, [0] * n, np.zeros(n)).shape == (n,)
    T, V = arm.energy(np.zeros(n), np.ones(n))
    assert isinstance(T, float) and isinstance(V, float)
    assert arm.energy(Q, Q)[0].shape == (2, 5)
    D, b = arm.mass_and_bias(np.zeros(n), np.zeros(n))
    assert D.shape == (n, n) and b.shape == (n,)
    ne = arm.newton_euler(np.zeros(n), np.zeros(n), np.zeros(n))
    assert ne.f.shape == (n, 3) and ne.u.shape == (n,)


def test_the_single_state_kernel_leaves_batches_and_lists_to_the_general_path():
    """It returns None (so the caller validates and batches) for anything but one float state:
    a batch is never unpacked row by row, and a list, a wrong length or inf are refused."""
    arm = Arm.preset("planar-rrr")
    f = arm.kernels.get("tau", "state")
    n = arm.n
    one = np.zeros(n)
    assert f(one, one, one) is not None
    for bad in (np.zeros((1000, n)), np.zeros((n, n)), [0.0] * n, np.zeros(n + 1),
                np.array([0.0, np.inf, 0.0]), np.array(["a", "b", "c"])):
        assert f(bad, one, one) is None
        assert f(one, one, bad) is None


def test_right_angles_snap_exactly_and_nothing_else_does():
    """cos and sin of DH offsets at multiples of π/2 are exact (the planar kernels fold), while
    a small angle keeps its value (snapping 1e-12 rad would move the arm by 1e-12)."""
    assert snapped_cos_sin(math.pi / 2) == (0.0, 1.0)
    assert snapped_cos_sin(math.radians(270)) == (0.0, -1.0)
    assert snapped_cos_sin(-math.pi) == (-1.0, 0.0)
    assert snapped_cos_sin(1e-12) == (math.cos(1e-12), math.sin(1e-12))
    assert snapped_cos_sin(math.pi / 2 + 1e-9)[0] != 0.0


def test_forward_dynamics_refuses_a_state_where_d_is_singular():
    """The seed's arm with nothing at the base: D(q) is singular where joint 3 sits on the base
    axis (q2 = −l1), though not at q = 0; q̈ is not determined there, one state or a batch."""
    p = RPRParams(lc1=0.0, I1z=0.0, I2z=0.0)
    arm = Arm.from_dict(Arm.from_rpr(p).to_dict())
    good = np.array([0.3, 0.1, 0.2])
    assert np.isfinite(arm.forward_dynamics(good, good, good)).all()
    bad = np.array([0.3, -p.l1, 0.2])
    with pytest.raises(ValueError, match="singular"):
        arm.forward_dynamics(bad, good, good)
    with pytest.raises(ValueError, match="singular"):
        arm.forward_dynamics(np.stack([good, bad]), good, good)


@pytest.mark.parametrize("name", Arm.presets())
def test_a_batch_gives_each_states_own_numbers(name: str) -> None:
    """Every kernel over a batch equals it state by state (a Cartesian arm's D and g do not
    depend on q: its batch kernels meet plain floats)."""
    arm = Arm.from_dict(Arm.preset(name).to_dict())
    rng = np.random.default_rng(11)
    lo = np.array([-1.0 if lim is None else lim[0] for lim in arm.limits])
    hi = np.array([1.0 if lim is None else lim[1] for lim in arm.limits])
    Q = rng.uniform(lo, hi, (6, arm.n))
    QD, U = rng.normal(size=(6, arm.n)), rng.normal(size=(6, arm.n))
    batch = (arm.forward_dynamics(Q, QD, U), arm.inverse_dynamics(Q, QD, U),
             arm.inertia_matrix(Q), arm.gravity_vector(Q), arm.christoffel_symbols(Q))
    for i in range(6):
        one = (arm.forward_dynamics(Q[i], QD[i], U[i]), arm.inverse_dynamics(Q[i], QD[i], U[i]),
               arm.inertia_matrix(Q[i]), arm.gravity_vector(Q[i]),
               arm.christoffel_symbols(Q[i]))
        for b, o in zip(batch, one):
            np.testing.assert_allclose(b[i], o, rtol=1e-12, atol=1e-12)
