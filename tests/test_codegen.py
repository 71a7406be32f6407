"""rpr_core.codegen: the committed kernels are what the derivation generates, and nothing stale."""

from __future__ import annotations

import pytest
import sympy as sp

from rpr_core import _generated, codegen, symbolic


def test_generated_module_is_up_to_date(derivation):
    """Regenerating ``_generated.py`` gives the committed text (``python -m rpr_core.codegen``)."""
    assert codegen.TARGET.read_text() == codegen.generate()


def test_generated_module_has_every_kernel():
    for name in ("inertia", "christoffel", "coriolis", "gravity", "potential", "kinetic",
                 "mass_and_bias", "inertia_dot", "constants", "tau", "mass_bias", "tau_batch",
                 "mass_bias_batch",
                 "inverse_dynamics_state", "forward_dynamics_state"):
        assert callable(getattr(_generated, name)), name


def test_a_wrong_plan_is_refused(derivation):
    """The guard before printing a fast kernel fails on a plan that is not the derivation."""
    tau, _ = symbolic.kernel_plans()
    wrong = list(derivation.tau)
    wrong[2] = wrong[2] + derivation.sym.qdd[1] * sp.Rational(1, 1000)
    with pytest.raises(AssertionError, match="differs from derive"):
        codegen._check_plan(tau, wrong)


def test_printer_avoids_pow_for_squares():
    x, y = sp.symbols("x y")
    assert codegen._code(x**2 * y) == "x*x*y"
    assert codegen._code((x + y) ** 2) == "(x + y)*(x + y)"
    assert codegen._code(sp.Integer(2) * x) == "2.0*x"
    assert codegen._code(sp.Integer(0)) == "0.0"


def test_float_and_batch_plan_kernels_agree_with_the_public_functions():
    """``tau`` / ``mass_bias`` over floats (the simulation's hot path calls ``mass_bias``) and
    their ``_batch`` twins over arrays give the library's τ, D and h."""
    import numpy as np

    from rpr_core import RPRParams, dynamics, inertia_matrix, inverse_dynamics

    p = RPRParams()
    k = p.kernel_constants
    q, qd, qdd = [0.3, 0.1, -0.2], [0.5, -0.1, 1.0], [1.0, 2.0, 3.0]
    np.testing.assert_allclose(_generated.tau(*q, *qd, *qdd, k),
                               inverse_dynamics(q, qd, qdd, p), rtol=1e-14)
    out = _generated.mass_bias(*q, *qd, k)
    D = inertia_matrix(q, p)
    np.testing.assert_allclose(out[:6], [D[0, 0], D[0, 1], D[0, 2], D[1, 1], D[1, 2], D[2, 2]],
                               rtol=1e-14)
    np.testing.assert_allclose(out[6:], inverse_dynamics(q, qd, [0.0] * 3, p), rtol=1e-14)
    cols = [np.array([v, v]) for v in q + qd + qdd]
    batch = _generated.tau_batch(*cols, k, sincos=dynamics._sincos)
    np.testing.assert_allclose(np.array(batch)[:, 1], inverse_dynamics(q, qd, qdd, p),
                               rtol=1e-14)
