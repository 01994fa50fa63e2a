"""Tests of the bounded Levenberg-Marquardt solver (ipb_sim.diagnose.lm)."""
import numpy as np
import pytest

from ipb_sim.diagnose.lm import levenberg_marquardt

T = np.linspace(0.0, 2.0, 40)


def _problem(a_true=1.3, b_true=-0.7):
    y = a_true * np.exp(b_true * T)

    def fun(x):
        return x[0] * np.exp(x[1] * T) - y

    def jac(x):
        e = np.exp(x[1] * T)
        return np.stack([e, x[0] * T * e], axis=1)

    return fun, jac


@pytest.mark.parametrize("max_iter", [1, 2, 3, 20])
def test_jacobian_is_that_of_the_returned_point(max_iter):
    # The standard errors come from res.jac: it must be the Jacobian at res.x, also when the
    # iteration budget ends right after an accepted step (the old code returned the Jacobian
    # of the point before that step).
    fun, jac = _problem()
    res = levenberg_marquardt(fun, jac, np.array([0.5, 0.2]), np.full(2, -np.inf), np.full(2, np.inf),
                              max_iter=max_iter)
    np.testing.assert_allclose(res.jac, jac(res.x), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(res.fun, fun(res.x), rtol=1e-12, atol=1e-12)


def test_converges_to_the_closed_form_minimum():
    fun, jac = _problem()
    res = levenberg_marquardt(fun, jac, np.array([0.5, 0.2]), np.full(2, -np.inf), np.full(2, np.inf),
                              max_iter=50, ftol=1e-14)
    np.testing.assert_allclose(res.x, [1.3, -0.7], rtol=1e-6)


def test_bounds_hold():
    fun, jac = _problem()
    res = levenberg_marquardt(fun, jac, np.array([0.5, 0.2]), np.array([0.0, -0.5]), np.array([np.inf, 1.0]),
                              max_iter=50)
    assert res.x[1] >= -0.5
    assert res.x[1] == pytest.approx(-0.5)


def test_sparse_jacobian_gives_the_dense_solution():
    from scipy import sparse
    fun, jac = _problem()
    lo, hi = np.full(2, -np.inf), np.full(2, np.inf)
    dense = levenberg_marquardt(fun, jac, np.array([0.5, 0.2]), lo, hi, max_iter=30)
    sp = levenberg_marquardt(fun, lambda x: sparse.csr_matrix(jac(x)), np.array([0.5, 0.2]), lo, hi, max_iter=30)
    np.testing.assert_allclose(sp.x, dense.x, rtol=1e-9)
    assert sparse.issparse(sp.jac)
