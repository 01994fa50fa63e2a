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

A Jacobian of a shooting problem costs one plant simulation per parameter and
per state component (11-14), a trial step one.  When an accepted step lowered
the cost as the linear model predicted (gain ratio >= :data:`REUSE_GAIN`), the
Jacobian still describes the residual there, so up to :data:`REUSE_STEPS`
further steps are taken with it (a chord step: the gradient of the new
residual with the old Jacobian) before a new one is evaluated.  That is where
these fits spent most Jacobians: after the first large step, an ill-conditioned
direction (the motor gain against the moving mass on a balancing run) is
crept along by steps whose damping shrinks threefold each, 7-8 Jacobians for
a fall of ~1e-5 of the cost, each step predicted exactly.  Convergence (an
accepted step lowering the cost by less than ``ftol``, or no step lowering it)
is only concluded on a freshly evaluated Jacobian, so a fit stops where it did.

The returned Jacobian is evaluated at the returned ``x`` (the standard errors
are computed from it): when the last iteration accepted a step, the
Jacobian is evaluated once more at the new point.
"""
from dataclasses import dataclass

import numpy as np
from scipy import sparse

from .spd import solve_spd

#: An accepted step whose cost fall is at least this share of the linear model's prediction
#: keeps the Jacobian for the next step.
REUSE_GAIN = 0.75
#: At most this many steps after the first on one Jacobian.
REUSE_STEPS = 4


@dataclass
class LMResult:
    """Solution ``x``, residual ``fun``, Jacobian ``jac`` at ``x``, evaluation counts."""

    x: np.ndarray
    fun: np.ndarray
    jac: np.ndarray
    cost: float
    nfev: int
    njev: int


class _Normal:
    """The normal equations ``J^T J`` of one Jacobian, solved with damping on a free set."""

    def __init__(self, J):
        self.J = J
        self.is_sparse = sparse.issparse(J)
        self.H = (J.T @ J).tocsc() if self.is_sparse else J.T @ J
        d = (self.H.diagonal() if self.is_sparse else np.diag(self.H)).copy()
        d[d <= 0] = 1.0
        self.d = d

    def gradient(self, r):
        return np.asarray(self.J.T @ r).reshape(-1)

    def step(self, g, free, lam):
        """The damped step on the ``free`` unknowns (zero elsewhere); LinAlgError when singular."""
        step = np.zeros_like(g)
        if self.is_sparse:
            idx = np.nonzero(free)[0]
            Hf = self.H[idx][:, idx] + sparse.diags(lam * self.d[free], format="csc")
            step[free] = solve_spd(Hf, -g[free])  # J^T J + damping: positive definite
        else:
            Hf = self.H[np.ix_(free, free)] + lam * np.diag(self.d[free])
            step[free] = np.linalg.solve(Hf, -g[free])
        return step

    def predicted_fall(self, g, step, lam):
        """Fall of ``0.5 |r|^2`` the linear model predicts for ``step`` (solved with damping ``lam``)."""
        return 0.5 * float(lam * np.sum(self.d * step * step) - g @ step)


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
        Stop when an accepted step (on a fresh Jacobian) lowers the cost by less than this fraction.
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
    done = False
    for _ in range(max_iter):
        if not J_at_x:
            J = jac(x)
            njev += 1
            J_at_x = True
        normal = _Normal(J)
        for reuse in range(REUSE_STEPS + 1):
            fresh = reuse == 0
            g = normal.gradient(r)
            # Active set: a parameter on a bound whose gradient pushes it outwards stays put.
            active = ((x <= lower) & (g > 0)) | ((x >= upper) & (g < 0))
            free = ~active
            improved = False
            # A step on a reused Jacobian that fails says the Jacobian is out of date, not that
            # the damping is too small: it is renewed at once, the damping kept.
            for _try in range(8 if fresh else 1):
                try:
                    step = normal.step(g, free, lam)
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
                    gain = (cost - cost_new) / max(normal.predicted_fall(g, step, lam), 1e-300)
                    x, r, cost = x_new, r_new, cost_new
                    J_at_x = False
                    lam = max(lam / 3.0, 1e-9)
                    improved = True
                    break
                if fresh:
                    lam *= 4.0
            # Converged, or no descent, only judged on a fresh Jacobian; a reused one is renewed.
            if not improved or rel < ftol:
                done = fresh
                break
            if gain < REUSE_GAIN:
                break
        if done:
            break
    if not J_at_x and final_jac:
        J = jac(x)
        njev += 1
    return LMResult(x, r, J, cost, nfev, njev)
