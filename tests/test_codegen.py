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
                 "inertia_dot", "constants", "tau_batch", "mass_bias", "forward_dynamics",
                 "forward_dynamics_batch", "inverse_dynamics_state", "forward_dynamics_state"):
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
    """``mass_bias`` and ``forward_dynamics`` over floats (the simulation's hot path calls them)
    and the ``_batch`` kernels over arrays give the library's τ, D, h and q̈."""
    import numpy as np

    from rpr_core import RPRParams, dynamics, forward_dynamics, inertia_matrix, inverse_dynamics

    p = RPRParams()
    k = p.kernel_constants
    q, qd, qdd = [0.3, 0.1, -0.2], [0.5, -0.1, 1.0], [1.0, 2.0, 3.0]
    out = _generated.mass_bias(*q, *qd, k)
    D = inertia_matrix(q, p)
    np.testing.assert_allclose(out[:6], [D[0, 0], D[0, 1], D[0, 2], D[1, 1], D[1, 2], D[2, 2]],
                               rtol=1e-14)
    np.testing.assert_allclose(out[6:], inverse_dynamics(q, qd, [0.0] * 3, p), rtol=1e-14)
    tau = inverse_dynamics(q, qd, qdd, p)
    np.testing.assert_allclose(_generated.forward_dynamics(*q, *qd, *tau.tolist(), k), qdd,
                               rtol=1e-12)
    cols = [np.array([v, v]) for v in q + qd + qdd]
    batch = _generated.tau_batch(*cols, k, sincos=dynamics._sincos)
    np.testing.assert_allclose(np.array(batch)[:, 1], tau, rtol=1e-14)
    cols = [np.array([v, v]) for v in q + qd + tau.tolist()]
    batch = _generated.forward_dynamics_batch(*cols, k, sincos=dynamics._sincos)
    np.testing.assert_allclose(np.array(batch)[:, 1], forward_dynamics(q, qd, tau, p),
                               rtol=1e-12)


def test_a_pivot_that_is_not_positive_gives_none():
    """The LDLᵀ solve of the forward kernels returns None where D is not positive definite (the
    caller raises); a D with d33 = 0 (link 3 without mass or inertia) is one."""
    import numpy as np

    k = (0.5, 9.81, 2.0, 0.0, 0.0, 0.1, 1.0)  # l1, g, M23, K3 = lc3 m3, B3 = d33, A12, G1
    assert _generated.forward_dynamics(0.3, 0.1, -0.2, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0, k) is None
    cols = [np.array([v, v]) for v in (0.3, 0.1, -0.2, 0.0, 0.0, 0.0, 1.0, 1.0, 1.0)]
    assert _generated.forward_dynamics_batch(*cols, k, sincos=lambda x: (np.cos(x), np.sin(x))
                                             ) is None
