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


@pytest.mark.parametrize("seed", [0, 1])
def test_an_ill_conditioned_linear_problem_reuses_its_jacobian(seed):
    # A weak direction (singular values 1 and 1e-4) is crept along by steps whose damping
    # shrinks each time, each predicted exactly by the linear model: those steps reuse the
    # Jacobian, and the fit still ends at the least-squares solution.
    rng = np.random.default_rng(seed)
    u, _ = np.linalg.qr(rng.normal(size=(200, 3)))
    v, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    A = u @ np.diag([1.0, 0.1, 1e-4]) @ v.T
    b = rng.normal(size=200)
    calls = []

    def jac(x):
        calls.append(1)
        return A

    res = levenberg_marquardt(lambda x: A @ x - b, jac, np.zeros(3), np.full(3, -np.inf), np.full(3, np.inf),
                              max_iter=40, ftol=1e-14)
    best = np.linalg.lstsq(A, b, rcond=None)[0]
    assert res.cost == pytest.approx(0.5 * float(np.sum((A @ best - b) ** 2)), rel=1e-9)
    assert res.nfev - 1 > 2 * res.njev  # accepted and tried steps outnumber the Jacobians
    assert len(calls) == res.njev
