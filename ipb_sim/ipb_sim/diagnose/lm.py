"""A small bounded Levenberg-Marquardt solver on the normal equations.

The shooting problems have thousands of residuals but < ~150 unknowns, so
``J^T J`` is small; solving it directly avoids the dense SVD that
``scipy.optimize.least_squares`` performs every iteration (which dominates
the run time on a loaded 2-core machine).  Bounds are enforced by clipping
the step (projected LM), which is enough for the simple box constraints of
physical parameters.

The Jacobian may be a ``scipy.sparse`` matrix (the shooting problems'
block-arrow structure): ``J^T J`` then stays sparse and the step is solved
by sparse LU, so an iteration costs time linear in the number of segments.

The returned Jacobian is evaluated at the returned ``x`` (the standard errors
are computed from it): when the last iteration accepted a step, the
Jacobian is evaluated once more at the new point.
"""
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from .spd import solve_spd


@dataclass
class LMResult:
    """Solution ``x``, residual ``fun``, Jacobian ``jac`` at ``x``, evaluation counts."""

    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray
    cost: float
    nfev: int
    njev: int


def levenberg_marquardt(fun, jac, x0, lower, upper, max_iter=20, ftol=1e-6, lam0=1e-3, final_jac=True):
    """Minimise ``0.5 * |fun(x)|^2`` for ``lower <= x <= upper``.

    Parameters
    ----------
    fun : callable x -> residual vector
    jac : callable x -> Jacobian (m, n)
    x0 : array (n,)
    lower, upper : arrays (n,)
    max_iter : int
        Jacobian evaluations at most.
    ftol : float
        Stop when an accepted step lowers the cost by less than this fraction.
    final_jac : bool
        Evaluate the Jacobian at the returned ``x`` if the last one was not (else ``jac``
        of the result may belong to an earlier point).
    """
    x = np.clip(np.asarray(x0, dtype=float), lower, upper)
    r = fun(x)
    cost = 0.5 * float(r @ r)
    nfev, njev = 1, 0
    lam = lam0
    J = None
    J_at_x = False  # whether J was evaluated at the current x
    for _ in range(max_iter):
        if not J_at_x:
            J = jac(x)
            njev += 1
            J_at_x = True
        is_sparse = sparse.issparse(J)
        g = np.asarray(J.T @ r).reshape(-1)
        H = (J.T @ J).tocsc() if is_sparse else J.T @ J
        d = (H.diagonal() if is_sparse else np.diag(H)).copy()
        d[d <= 0] = 1.0
        # Active set: a parameter on a bound whose gradient pushes it outwards stays put.
        active = ((x <= lower) & (g > 0)) | ((x >= upper) & (g < 0))
        free = ~active
        improved = False
        for _try in range(8):
            step = np.zeros_like(x)
            try:
                if is_sparse:
                    idx = np.nonzero(free)[0]
                    Hf = H[idx][:, idx] + sparse.diags(lam * d[free], format="csc")
                    step[free] = solve_spd(Hf, -g[free])  # J^T J + damping: positive definite
                else:
                    Hf = H[np.ix_(free, free)] + lam * np.diag(d[free])
                    step[free] = np.linalg.solve(Hf, -g[free])
            except np.linalg.LinAlgError:
                lam *= 10
                continue
            x_new = np.clip(x + step, lower, upper)
            r_new = fun(x_new)
            nfev += 1
            with np.errstate(over="ignore", invalid="ignore"):  # a diverging trial step: rejected below
                cost_new = 0.5 * float(r_new @ r_new)
            if np.isfinite(cost_new) and cost_new < cost:
                rel = (cost - cost_new) / max(cost, 1e-300)
                x, r, cost = x_new, r_new, cost_new
                J_at_x = False
                lam = max(lam / 3.0, 1e-9)
                improved = True
                break
            lam *= 4.0
        if not improved or rel < ftol:
            break
    if not J_at_x and final_jac:
        J = jac(x)
        njev += 1
    return LMResult(x, r, J, cost, nfev, njev)
