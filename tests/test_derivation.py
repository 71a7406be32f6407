"""rpr_core.derivation: the symbolic derivation of any DH arm, checked three ways.

1. The seed's RPR, described by its DH table, gives rpr_core.symbolic's D, c_ijk, P, g (after
   renaming the symbols), and rpr_core's numbers, Newton-Euler included.
2. The two-link planar elbow gives the formulas of Spong, Hutchinson & Vidyasagar (section 7.4,
   "two-link revolute joint arm"), typed in here from the book.
3. Random arms of 1-4 joints agree with Pinocchio (D, g, τ) at random states, and Newton-Euler's
   u equals Euler-Lagrange's τ (exactly, for the fixed arms).

Then the cache (disk, atomic, corrupt files, never executed), the background pool, the display
(short trig names, well-formed MathML) and the refusals.
"""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import sympy as sp
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rpr_core import RPRParams, derivation, symbolic
from rpr_core.dynamics import (
    christoffel_symbols,
    gravity_vector,
    inertia_matrix,
    inverse_dynamics,
)
from rpr_core.newton_euler import newton_euler

HALF_PI = math.pi / 2
REPO = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _cache_in_tmp(tmp_path, monkeypatch):
    """Every test caches into its own directory, never into the home directory."""
    monkeypatch.setenv("RPR_LAB_CACHE", str(tmp_path / "cache"))


def S(name: str, **assumptions: bool) -> sp.Symbol:
    return sp.Symbol(name, real=True, **assumptions)


def _joint(kind: str, a: float = 0.0, alpha: float = 0.0, d: float = 0.0,
           theta: float = 0.0) -> dict[str, Any]:
    return {"type": kind, "a": a, "alpha": alpha, "d": d, "theta": theta}


def _link(mass: float, com: list[float], diag: list[float]) -> dict[str, Any]:
    return {"mass": mass, "com": com,
            "inertia": [[diag[r] if r == c else 0.0 for c in range(3)] for r in range(3)]}


def rpr_description(p: RPRParams) -> dict[str, Any]:
    """The seed's arm from its DH table (rpr_core.kinematics.dh_table): COMs and inertias
    moved into DH frame i. Link 1's COM is l_c1 along z_1 (the slider's axis, seed geometry);
    link 2's is at the origin of frame 2 (joint 3); link 3's is l_c3 from joint 3 along x_3,
    whose origin is l_3 further on. The out-of-page axis z_0 is y_1, z_2 and z_3."""
    return {"name": "rpr",
            "joints": [_joint("R", alpha=HALF_PI, theta=HALF_PI),
                       _joint("P", alpha=-HALF_PI, d=p.l1),
                       _joint("R", a=p.l3, theta=-HALF_PI)],
            "links": [_link(p.m1, [0.0, 0.0, p.lc1], [0.0, p.I1z, 0.0]),
                      _link(p.m2, [0.0, 0.0, 0.0], [0.0, 0.0, p.I2z]),
                      _link(p.m3, [p.lc3 - p.l3, 0.0, 0.0], [0.0, 0.0, p.I3z])],
            "gravity": [0.0, -p.g, 0.0]}


def elbow_description(l1=1.0, l2=0.8, lc1=0.45, lc2=0.35) -> dict[str, Any]:
    """Spong's two-link planar elbow: COMs on each link's x axis, ℓ_ci from joint i."""
    return {"joints": [_joint("R", a=l1), _joint("R", a=l2)],
            "links": [_link(2.0, [lc1 - l1, 0.0, 0.0], [0.01, 0.2, 0.25]),
                      _link(1.5, [lc2 - l2, 0.0, 0.0], [0.02, 0.1, 0.12])],
            "gravity": [0.0, -9.81, 0.0]}


def cylindrical_description() -> dict[str, Any]:
    return {"joints": [_joint("R", d=0.5), _joint("P", alpha=-HALF_PI, d=0.3),
                       _joint("P", d=0.2)],
            "links": [_link(5.0, [0, 0, -0.25], [0.1, 0.1, 0.05]),
                      _link(2.0, [0, 0, -0.15], [0.02, 0.02, 0.01]),
                      _link(1.0, [0, 0, -0.1], [0.01, 0.01, 0.005])],
            "gravity": [0.0, 0.0, -9.81]}


def scara_description() -> dict[str, Any]:
    return {"joints": [_joint("R", a=0.4, d=0.3), _joint("R", a=0.3, alpha=math.pi),
                       _joint("P"), _joint("R", d=0.1)],
            "links": [_link(4.0, [-0.2, 0, 0], [0.01, 0.05, 0.05]),
                      _link(3.0, [-0.15, 0, 0], [0.01, 0.03, 0.03]),
                      _link(1.0, [0, 0, 0.1], [0.005, 0.005, 0.001]),
                      _link(0.5, [0, 0, 0.02], [0.001, 0.001, 0.001])],
            "gravity": [0.0, 0.0, -9.81]}


@pytest.fixture(scope="module")
def rpr() -> derivation.Derivation:
    return derivation.derive(rpr_description(RPRParams()), cache=False)


@pytest.fixture(scope="module")
def elbow() -> derivation.Derivation:
    return derivation.derive(elbow_description(), cache=False)


def zero(expr: Any) -> bool:
    """True when ``expr`` is identically 0: angle sums expanded, then s² = 1 − c²."""
    e = sp.expand(sp.expand_trig(sp.sympify(expr)))
    qs = {x for x in e.free_symbols if x.name.startswith("q_")}
    e = sp.expand(e.subs({sp.sin(q) ** 2: 1 - sp.cos(q) ** 2 for q in qs}))
    return bool(e == 0)


def evaluate(d: derivation.Derivation, key: str, q, qd=None, qdd=None) -> np.ndarray:
    n = d.n
    zeros = np.zeros(n)
    f = d.function(key)
    return np.asarray(f(q, zeros if qd is None else qd, zeros if qdd is None else qdd),
                      dtype=float)


# ----------------------------------------------------------------------------------------------
# 1. The seed's RPR

def _seed_names() -> dict[sp.Symbol, Any]:
    """derivation's names of the RPR's numbers -> rpr_core.symbolic's."""
    s = symbolic.symbols()
    return {S("d_2"): s.l1, S("a_3"): s.l3, S("r_{c1,z}"): s.lc1, S("r_{c3,x}"): s.lc3 - s.l3,
            S("I_{1,yy}"): s.I1z, S("I_{2,zz}"): s.I2z, S("I_{3,zz}"): s.I3z}


def test_rpr_names_each_number_of_its_dh_description(rpr):
    p = RPRParams()
    assert dict(rpr.values) == {
        "d_2": p.l1, "a_3": p.l3, "m_1": p.m1, "m_2": p.m2, "m_3": p.m3,
        "r_{c1,z}": p.lc1, "r_{c3,x}": p.lc3 - p.l3,
        "I_{1,yy}": p.I1z, "I_{2,zz}": p.I2z, "I_{3,zz}": p.I3z, "g": p.g}
    assert rpr.types == "RPR"


def test_rpr_gives_the_seeds_D_c_P_g(rpr):
    seed = symbolic.derive()
    names = _seed_names()

    def mine(key: str) -> Any:
        return rpr.expr(key).xreplace(names)

    for i in range(3):
        for j in range(i, 3):
            assert zero(mine(f"d{i + 1}{j + 1}") - seed.D[i, j]), (i, j)
        assert zero(mine(f"g{i + 1}") - seed.g[i]), i
        for j in range(3):
            for k in range(3):
                key = f"c{i + 1}{j + 1}{k + 1}"
                assert zero(mine(key) - seed.christoffel[i][j][k]), key
    assert zero(mine("P") - seed.P)
    assert all(zero(x) for x in sp.Matrix(mine("D")) - seed.D)


def test_rpr_numbers_are_rpr_cores(rpr):
    p = RPRParams(m1=1.3, m2=0.7, m3=2.1, l1=0.6, lc1=0.2, lc3=0.3, l3=0.5,
                  I1z=0.05, I2z=0.03, I3z=0.02, g=9.7)
    d = derivation.derive(rpr_description(p), cache=False)
    assert d.srepr == rpr.srepr  # the same symbols: only the values differ
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, qd, qdd = rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)
        np.testing.assert_allclose(evaluate(d, "D", q), inertia_matrix(q, p), atol=1e-12)
        np.testing.assert_allclose(evaluate(d, "g", q).ravel(), gravity_vector(q, p),
                                   atol=1e-12)
        c = np.array([[[evaluate(d, f"c{i}{j}{k}", q) for k in (1, 2, 3)] for j in (1, 2, 3)]
                      for i in (1, 2, 3)])
        np.testing.assert_allclose(c, christoffel_symbols(q, p), atol=1e-12)
        np.testing.assert_allclose(evaluate(d, "tau", q, qd, qdd).ravel(),
                                   inverse_dynamics(q, qd, qdd, p), atol=1e-11)


def test_rpr_newton_euler_follows_the_seeds_conventions():
    """ω, α, a_c, f, τ of each link in its frame are rpr_core.newton_euler's (eqs. 27-46)."""
    p = RPRParams()
    d = derivation.derive(rpr_description(p), cache=False)
    rng = np.random.default_rng(3)
    for _ in range(4):
        q, qd, qdd = rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)
        ref = newton_euler(q, qd, qdd, p)
        for i in range(3):
            for name in ("omega", "alpha", "a_c", "f", "tau"):
                np.testing.assert_allclose(evaluate(d, f"ne_{name}{i + 1}", q, qd, qdd).ravel(),
                                           getattr(ref, name)[i], atol=1e-11,
                                           err_msg=f"{name}{i + 1}")
        np.testing.assert_allclose(evaluate(d, "ne_u", q, qd, qdd).ravel(), ref.u, atol=1e-11)


# ----------------------------------------------------------------------------------------------
# 2. The two-link planar elbow, as Spong prints it

def test_planar_elbow_is_spongs(elbow):
    q1, q2 = S("q_1"), S("q_2")
    qd1, qd2, qdd1, qdd2 = S("qdot_1"), S("qdot_2"), S("qddot_1"), S("qddot_2")
    m1, m2, g = S("m_1", positive=True), S("m_2", positive=True), S("g", positive=True)
    l1 = S("a_1")
    lc1, lc2 = S("a_1") + S("r_{c1,x}"), S("a_2") + S("r_{c2,x}")  # ℓ_ci = a_i + r_{ci,x}
    I1, I2 = S("I_{1,zz}"), S("I_{2,zz}")
    c1, c2, s1, s2 = sp.cos(q1), sp.cos(q2), sp.sin(q1), sp.sin(q2)
    c12, s12 = sp.cos(q1 + q2), sp.sin(q1 + q2)
    d11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * c2) + I1 + I2
    d12 = m2 * (lc2**2 + l1 * lc2 * c2) + I2
    d22 = m2 * lc2**2 + I2
    h = -m2 * l1 * lc2 * s2
    christoffel = {"c111": 0, "c121": h, "c211": h, "c221": h,
                   "c112": -h, "c122": 0, "c212": 0, "c222": 0}
    P = (m1 * lc1 + m2 * l1) * g * s1 + m2 * lc2 * g * s12
    g1 = (m1 * lc1 + m2 * l1) * g * c1 + m2 * lc2 * g * c12
    g2 = m2 * lc2 * g * c12
    tau1 = d11 * qdd1 + d12 * qdd2 + h * qd1 * qd2 + h * qd2 * qd1 + h * qd2**2 + g1
    tau2 = d12 * qdd1 + d22 * qdd2 - h * qd1**2 + g2
    book = {"d11": d11, "d12": d12, "d22": d22, "P": P, "g1": g1, "g2": g2,
            "tau1": tau1, "tau2": tau2, **christoffel}
    for key, expected in book.items():
        assert sp.expand(elbow.expr(key) - expected) == 0, key
    assert sp.expand(sp.Matrix(elbow.expr("C")) - sp.Matrix(
        [[h * qd2, h * (qd1 + qd2)], [-h * qd1, 0]])) == sp.zeros(2, 2)
    assert elbow.values["r_{c1,x}"] == pytest.approx(0.45 - 1.0)


def test_planar_inertia_about_x_and_y_plays_no_part_in_D(elbow):
    names = {s.name for s in sp.Matrix(elbow.expr("D")).free_symbols}
    assert {"I_{1,zz}", "I_{2,zz}"} <= names
    assert not {n for n in names if n.endswith(("xx}", "yy}"))}


# ----------------------------------------------------------------------------------------------
# 3. Random arms against Pinocchio; Newton-Euler against Euler-Lagrange

def _dh_se3(j: dict[str, Any]) -> Any:
    """Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α) as a ``pin.SE3``."""
    import pinocchio as pin

    ct, st_, ca, sa = (math.cos(j["theta"]), math.sin(j["theta"]),
                       math.cos(j["alpha"]), math.sin(j["alpha"]))
    R = np.array([[ct, -st_ * ca, st_ * sa], [st_, ct * ca, -ct * sa], [0.0, sa, ca]])
    return pin.SE3(R, np.array([j["a"] * ct, j["a"] * st_, j["d"]]))


def _pinocchio_from_dh(desc: dict[str, Any]) -> Any:
    """A ``pinocchio.Model`` of a DH description: joint i turns or slides about z of DH frame
    i−1 (where the previous link's constant DH transform puts it); link i's inertia is given in
    DH frame i, which is joint i's frame times the constant part of A_i."""
    import pinocchio as pin

    model = pin.Model()
    parent, placement = 0, pin.SE3.Identity()
    for i, (j, link) in enumerate(zip(desc["joints"], desc["links"])):
        kind = pin.JointModelRZ() if j["type"] == "R" else pin.JointModelPZ()
        jid = model.addJoint(parent, kind, placement, f"q{i + 1}")
        X = _dh_se3(j)
        Y = pin.Inertia(link["mass"], np.array(link["com"], dtype=float),
                        np.array(link["inertia"], dtype=float))
        model.appendBodyToJoint(jid, Y, X)
        parent, placement = jid, X
    model.gravity.linear = np.array(desc["gravity"], dtype=float)
    return model


def test_the_pinocchio_helper_is_the_seeds_arm():
    """The helper itself, against rpr_core for the seed's RPR (so that a wrong helper fails)."""
    import pinocchio as pin

    p = RPRParams()
    model = _pinocchio_from_dh(rpr_description(p))
    data = model.createData()
    rng = np.random.default_rng(11)
    for _ in range(3):
        q, qd, qdd = rng.uniform(-1, 1, 3), rng.uniform(-2, 2, 3), rng.uniform(-3, 3, 3)
        np.testing.assert_allclose(pin.rnea(model, data, q, qd, qdd),
                                   inverse_dynamics(q, qd, qdd, p), atol=1e-10)


_RIGHT = st.sampled_from([0.0, HALF_PI, -HALF_PI, math.pi])
_LENGTH = st.one_of(st.just(0.0), st.floats(-0.6, 0.6, allow_nan=False))


@st.composite
def random_arm(draw) -> dict[str, Any]:
    """1-4 joints, random types and DH numbers; one α at most off the right angles (a generic α
    multiplies the size of every expression), θ offsets anything; full random inertias."""
    n = draw(st.integers(1, 4))
    generic = draw(st.integers(0, n))  # the joint (1-based) whose α is generic; 0 for none
    joints = []
    for i in range(1, n + 1):
        alpha = draw(st.floats(-3.0, 3.0) if i == generic else _RIGHT)
        kind = draw(st.sampled_from("RP"))
        theta = draw(st.floats(-3.0, 3.0) if kind == "R" else _RIGHT)
        joints.append(_joint(kind, draw(_LENGTH), alpha, draw(_LENGTH), theta))
    links = []
    for _ in range(n):
        A = np.array(draw(st.lists(st.floats(-0.4, 0.4), min_size=9, max_size=9))).reshape(3, 3)
        inertia = A @ A.T + 1e-3 * np.eye(3)
        links.append({"mass": draw(st.floats(0.2, 3.0)),
                      "com": draw(st.lists(_LENGTH, min_size=3, max_size=3)),
                      "inertia": inertia.tolist()})
    gravity = draw(st.one_of(st.just([0.0, 0.0, -9.81]),
                             st.lists(st.floats(-10, 10), min_size=3, max_size=3)))
    return {"joints": joints, "links": links, "gravity": gravity}


@settings(max_examples=8, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow])
@given(desc=random_arm())
def test_random_arms_agree_with_pinocchio(desc):
    import pinocchio as pin

    d = derivation.derive(desc, cache=False)
    model = _pinocchio_from_dh(desc)
    data = model.createData()
    rng = np.random.default_rng(5)
    n = d.n
    for _ in range(3):
        q, qd, qdd = rng.uniform(-1.5, 1.5, n), rng.uniform(-2, 2, n), rng.uniform(-3, 3, n)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(evaluate(d, "D", q), M, rtol=1e-9, atol=1e-12)
        g_ref = pin.computeGeneralizedGravity(model, data, q)
        np.testing.assert_allclose(evaluate(d, "g", q).ravel(), g_ref, rtol=1e-9,
                                   atol=1e-9 * (1 + np.abs(g_ref).max()))
        tau_ref = pin.rnea(model, data, q, qd, qdd)
        scale = 1 + np.abs(tau_ref).max()
        for key in ("tau", "ne_u"):
            np.testing.assert_allclose(evaluate(d, key, q, qd, qdd).ravel(), tau_ref,
                                       rtol=1e-9, atol=1e-9 * scale, err_msg=key)


@pytest.mark.parametrize("make", [elbow_description, cylindrical_description,
                                  scara_description,
                                  lambda: rpr_description(RPRParams())])
def test_newton_euler_u_is_tau_exactly(make):
    d = derivation.derive(make(), cache=False)
    diff = sp.Matrix(d.expr("ne_u")) - sp.Matrix(d.expr("tau"))
    assert diff.applyfunc(sp.expand) == sp.zeros(d.n, 1)


# ----------------------------------------------------------------------------------------------
# 5. The disk cache

def _files(tmp_path: Path) -> list[str]:
    return sorted(p.name for p in (tmp_path / "cache").iterdir())


def test_the_second_call_reads_the_cache_without_deriving(tmp_path, monkeypatch):
    first = derivation.derive(elbow_description())
    assert not first.from_cache
    assert _files(tmp_path) == [f"{first.key}.v{derivation.FORMAT}.json"]

    def refuse(*args: Any) -> None:
        raise AssertionError("derived again")

    monkeypatch.setattr(derivation, "_derive", refuse)
    start = time.perf_counter()
    second = derivation.derive(elbow_description())
    assert time.perf_counter() - start < 0.5
    assert second.from_cache
    assert dict(second.latex) == dict(first.latex)
    assert dict(second.mathml) == dict(first.mathml)
    assert dict(second.values) == dict(first.values)
    assert second.keys() == first.keys()


def test_a_cached_arm_opens_without_sympy(tmp_path):
    desc = elbow_description()
    derivation.derive(desc)
    code = ("import json, sys\nfrom rpr_core import derivation\n"
            "d = derivation.derive(json.loads(sys.argv[1]))\n"
            "assert d.from_cache, 'not from the cache'\n"
            "assert 'sympy' not in sys.modules, 'sympy was imported'\n")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    subprocess.run([sys.executable, "-c", code, json.dumps(desc)], check=True, env=env,
                   cwd=REPO)


def test_cached_expressions_are_the_derived_ones(tmp_path):
    first = derivation.derive(elbow_description())
    second = derivation.derive(elbow_description())
    assert second.from_cache
    for key in ("D", "c121", "tau", "ne_f2"):
        assert second.expr(key) == first.expr(key)


@pytest.mark.parametrize("damage", [
    b"", b"{not json", b"[1, 2, 3]", b'{"format": 1}', b"\xff\xfe\x00garbage",
    "truncate", "wrong-key", "wrong-types"])
def test_a_damaged_cache_file_is_derived_again(tmp_path, damage):
    good = derivation.derive(elbow_description())
    path = tmp_path / "cache" / f"{good.key}.v{derivation.FORMAT}.json"
    text = path.read_bytes()
    if damage == "truncate":
        data = text[: len(text) // 2]
    elif damage in ("wrong-key", "wrong-types"):
        obj = json.loads(text)
        if damage == "wrong-key":
            obj["key"] = "0" * 64
        else:
            obj["latex"]["d11"] = 3
        data = json.dumps(obj).encode()
    else:
        data = damage
    path.write_bytes(data)
    again = derivation.derive(elbow_description())
    assert not again.from_cache
    assert dict(again.latex) == dict(good.latex)
    assert derivation.derive(elbow_description()).from_cache  # and the file was mended


def test_the_cache_never_executes_what_it_reads(tmp_path):
    good = derivation.derive(elbow_description())
    path = tmp_path / "cache" / f"{good.key}.v{derivation.FORMAT}.json"
    marker = tmp_path / "executed"
    obj = json.loads(path.read_text())
    obj["srepr"]["d11"] = f"__import__('pathlib').Path({str(marker)!r}).touch()"
    path.write_text(json.dumps(obj))
    d = derivation.derive(elbow_description())
    assert d.from_cache
    assert sp.expand(d.expr("d11") - good.expr("d11")) == 0  # derived again instead
    assert not marker.exists()


@pytest.mark.parametrize("text", [
    "__import__('os')", "Symbol('x').__class__", "Add(1, lambda: 2)",
    "Symbol('x', commutative=False)", "Float('1.5')", "Symbol(Integer(1))", "Add(*[1])"])
def test_srepr_text_outside_what_derivation_writes_is_refused(text):
    with pytest.raises(ValueError):
        derivation._parse_srepr(text)


def test_srepr_round_trips(elbow):
    for key in ("D", "c121", "P", "tau", "ne_tau2"):
        assert derivation._parse_srepr(elbow.srepr[key]) == elbow.expr(key)


def test_different_descriptions_do_not_collide(tmp_path):
    a = derivation.derive(elbow_description(lc2=0.35))
    b = derivation.derive(elbow_description(lc2=0.4))  # same symbols, other values
    c = derivation.derive(cylindrical_description())
    assert len({a.key, b.key, c.key}) == 3
    assert len(_files(tmp_path)) == 3
    again = [derivation.derive(x) for x in (elbow_description(lc2=0.35),
                                            elbow_description(lc2=0.4),
                                            cylindrical_description())]
    assert all(x.from_cache for x in again)
    assert again[0].values["r_{c2,x}"] == pytest.approx(0.35 - 0.8)
    assert again[1].values["r_{c2,x}"] == pytest.approx(0.4 - 0.8)
    assert again[2].types == "RPP"


def test_the_key_is_the_canonical_json_of_the_dynamics(tmp_path):
    import hashlib

    desc = elbow_description()
    spec = derivation.normalize(desc)
    expected = hashlib.sha256(json.dumps(spec, sort_keys=True, separators=(",", ":"))
                              .encode()).hexdigest()
    assert derivation.description_key(desc) == expected
    renamed = dict(desc, name="another", source="elsewhere", limits=[None, None])

    def as_ints(x: Any) -> Any:  # 0 and 0.0 are the same number
        if isinstance(x, dict):
            return {k: as_ints(v) for k, v in x.items()}
        if isinstance(x, list):
            return [as_ints(v) for v in x]
        return int(x) if isinstance(x, float) and x.is_integer() else x

    ints = as_ints(desc)
    assert type(ints["joints"][0]["a"]) is int
    assert derivation.description_key(renamed) == derivation.description_key(ints) == expected


def test_the_cache_directory_comes_from_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("RPR_LAB_CACHE", str(tmp_path / "elsewhere"))
    assert derivation.cache_dir() == tmp_path / "elsewhere"
    d = derivation.derive(elbow_description())
    assert (tmp_path / "elsewhere" / f"{d.key}.v{derivation.FORMAT}.json").is_file()
    monkeypatch.delenv("RPR_LAB_CACHE")
    assert derivation.cache_dir() == Path.home() / ".cache" / "rpr-lab" / "derivations"


def test_an_unwritable_cache_costs_only_the_cache(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv("RPR_LAB_CACHE", str(blocker / "cache"))
    d = derivation.derive(elbow_description())
    assert not d.from_cache and "d11" in d.latex


def test_writes_are_atomic(tmp_path, monkeypatch):
    """The file appears by os.replace of a finished temporary file; a failed write leaves none."""
    replaced = []
    real_replace = os.replace

    def spy(src: Any, dst: Any) -> None:
        replaced.append((Path(src).name, Path(dst).name, Path(src).stat().st_size))
        real_replace(src, dst)

    monkeypatch.setattr(derivation.os, "replace", spy)
    d = derivation.derive(elbow_description())
    (src, dst, size), = replaced
    assert src.endswith(".tmp") and dst == f"{d.key}.v{derivation.FORMAT}.json" and size > 0

    def fail(src: Any, dst: Any) -> None:
        raise OSError("disk full")

    monkeypatch.setattr(derivation.os, "replace", fail)
    derivation.derive(cylindrical_description())
    assert _files(tmp_path) == [dst]


# ----------------------------------------------------------------------------------------------
# The background pool

@pytest.fixture
def fresh_pool(monkeypatch):
    monkeypatch.setattr(derivation, "_futures", OrderedDict())
    monkeypatch.setattr(derivation, "_pool", None)
    yield
    if derivation._pool is not None:
        derivation._pool.shutdown(wait=True)


def test_a_second_request_gets_the_same_future(fresh_pool):
    first = derivation.derive_in_background(elbow_description())
    second = derivation.derive_in_background(elbow_description())
    assert first is second
    other = derivation.derive_in_background(cylindrical_description())
    assert other is not first
    assert first.result(timeout=120).latex["d11"].startswith("d_{11} = ")
    assert derivation.derive_in_background(elbow_description()) is first


def test_at_most_two_derivations_run_at_once(fresh_pool, monkeypatch):
    running, most, lock = [0], [0], threading.Lock()
    release = threading.Event()

    def slow(description: Any) -> str:
        with lock:
            running[0] += 1
            most[0] = max(most[0], running[0])
        release.wait(10)
        with lock:
            running[0] -= 1
        return "done"

    monkeypatch.setattr(derivation, "derive", slow)
    futures = [derivation.derive_in_background(elbow_description(lc1=0.1 * k))
               for k in range(1, 6)]
    time.sleep(0.3)
    assert most[0] == derivation.MAX_CONCURRENT == 2
    release.set()
    assert [f.result(timeout=10) for f in futures] == ["done"] * 5
    assert most[0] == 2


def test_a_failed_derivation_is_not_kept(fresh_pool, monkeypatch):
    def broken(description: Any) -> None:
        raise RuntimeError("boom")

    monkeypatch.setattr(derivation, "derive", broken)
    first = derivation.derive_in_background(elbow_description())
    with pytest.raises(RuntimeError):
        first.result(timeout=10)
    assert derivation.derive_in_background(elbow_description()) is not first


def test_a_bad_description_is_refused_before_the_pool(fresh_pool):
    with pytest.raises(ValueError, match=r"joints\[0\]\.type"):
        derivation.derive_in_background({"joints": [_joint("X")], "links": [_link(1, [0] * 3,
                                                                                  [0] * 3)]})


# ----------------------------------------------------------------------------------------------
# 6. The display

def test_short_trig_names(elbow):
    assert "c_{12}" in elbow.latex["g1"] and "c_{1}" in elbow.latex["g1"]
    assert "s_{2}" in elbow.latex["c121"]
    assert "s_{12}" in elbow.latex["P"]
    assert r"\cos" not in elbow.latex["tau"] and r"\sin" not in elbow.latex["tau"]
    scara = derivation.derive(scara_description(), cache=False)
    assert "c_{2}" in scara.latex["d11"]


def test_latex_reads_like_the_book(elbow):
    assert elbow.latex["d12"].startswith("d_{12} = d_{21} = ")
    assert elbow.latex["c121"].startswith("c_{121} = ")
    assert elbow.latex["C"].startswith(r"C(q, \dot{q}) = \begin{bmatrix}")
    assert elbow.latex["ne_a_c2"].startswith("a_{c,2} = ")
    assert elbow.latex["c111"] == "c_{111} = 0"
    assert r"\left(a_{1} + r_{c1,x}\right)^{2}" in elbow.latex["d11"]  # factored: m_1 ℓ_c1²


def test_every_entry_is_well_formed_mathml(elbow, rpr):
    for d in (elbow, rpr):
        assert d.keys() == tuple(d.mathml) == tuple(d.srepr)
        for key, text in d.mathml.items():
            root = ET.fromstring(text)
            assert root.tag == "{http://www.w3.org/1998/Math/MathML}math", key
            assert root.get("display") == "block"


def test_every_entry_key_is_there(elbow):
    n = 2
    expected = {"D", "C", "P", "g", "tau", "ne_u"}
    expected |= {f"d{i}{j}" for i in range(1, n + 1) for j in range(i, n + 1)}
    expected |= {f"c{i}{j}{k}" for i in (1, 2) for j in (1, 2) for k in (1, 2)}
    expected |= {f"C{k}{j}" for k in (1, 2) for j in (1, 2)}
    expected |= {f"{name}{i}" for name in ("g", "tau") for i in (1, 2)}
    expected |= {f"ne_{name}{i}" for name in ("omega", "alpha", "a_c", "f", "tau")
                 for i in (1, 2)}
    assert set(elbow.keys()) == expected


def test_angles_off_the_right_angles_are_symbols():
    desc = elbow_description()
    desc["joints"][1]["alpha"] = 0.3
    desc["joints"][0]["theta"] = 0.2
    d = derivation.derive(desc, cache=False)
    assert d.values["alpha_2"] == 0.3 and d.values["theta_1"] == 0.2
    assert r"\alpha_{2}" in d.latex["ne_omega2"] and r"\theta_{1}" in d.latex["P"]
    exact = derivation.derive(elbow_description(), cache=False)
    assert not {k for k in exact.values if k.startswith(("alpha", "theta"))}


def test_gravity_off_the_axes_has_components():
    desc = elbow_description()
    desc["gravity"] = [1.0, -9.0, 0.0]
    d = derivation.derive(desc, cache=False)
    assert d.values["g_x"] == 1.0 and d.values["g_y"] == -9.0 and "g" not in d.values


# ----------------------------------------------------------------------------------------------
# 7. Refusals

class _HasToDict:
    def __init__(self, data: dict[str, Any]) -> None:
        self.data = data

    def to_dict(self) -> dict[str, Any]:
        return self.data


def test_an_object_with_to_dict_is_accepted():
    assert derivation.description_key(_HasToDict(elbow_description())) == \
        derivation.description_key(elbow_description())


def _broken(path: str, value: Any) -> dict[str, Any]:
    desc = json.loads(json.dumps(elbow_description()))
    *head, last = path.split(".")
    target: Any = desc
    for part in head:
        target = target[int(part)] if part.isdigit() else target[part]
    if value is KeyError:
        del target[int(last) if last.isdigit() else last]
    else:
        target[int(last) if last.isdigit() else last] = value
    return desc


@pytest.mark.parametrize(("path", "value", "message"), [
    ("joints.1.type", "X", r"joints\[1\]\.type must be 'R' or 'P' \(got 'X'\)"),
    ("joints.0.a", float("nan"), r"joints\[0\]\.a must be finite"),
    ("joints.0.alpha", "0", r"joints\[0\]\.alpha must be a number"),
    ("joints.0.d", KeyError, r"joints\[0\]\.d is missing"),
    ("joints.1", 5, r"joints\[1\] must be an object"),
    ("links.0.mass", -1.0, r"links\[0\]\.mass must be > 0"),
    ("links.1.com", [0, 0], r"links\[1\]\.com must be a list of 3 numbers"),
    ("links.1.inertia", [[0, 1, 0], [0, 0, 0], [0, 0, 0]], r"links\[1\]\.inertia must be symm"),
    ("links.0.inertia", [[0, 0, 0]], r"links\[0\]\.inertia must be a 3x3"),
    ("gravity", [0, float("inf"), 0], r"gravity\[1\] must be finite"),
    ("links", [], r"links must be a list of 2 links"),
    ("joints", [], r"joints must be a list of 1 to 4 joints"),
    ("joints", [_joint("R")] * 5, r"joints must be a list of 1 to 4 joints"),
])
def test_a_bad_description_names_the_field(path, value, message):
    with pytest.raises(ValueError, match=message):
        derivation.derive(_broken(path, value), cache=False)


def test_a_description_that_is_not_an_object_is_refused():
    with pytest.raises(ValueError, match="description must be an object"):
        derivation.derive([1, 2, 3])


def test_rpr_core_does_not_import_sympy_or_the_derivation():
    env = dict(os.environ, PYTHONPATH=str(REPO))
    for code in ("import sys, rpr_core\n"
                 "assert 'rpr_core.derivation' not in sys.modules\n"
                 "assert 'sympy' not in sys.modules\n",
                 "import sys, rpr_core.derivation\n"
                 "assert 'sympy' not in sys.modules\n"):
        subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO, env=env)
