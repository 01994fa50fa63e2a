"""The MPC's quadratic programme, built once and re-solved with OSQP each cycle.

Condensed form in the closed-loop paradigm (Rossiter, "Model-Based Predictive
Control", 2003, ch. 4): the predicted input is ``u_k = -K s_k + v_k`` with the
discrete LQR gain ``K`` of the terminal cost, so the prediction
``s_{k+1} = (Ad - Bd K) s_k + Bd v_k`` is stable and, with the terminal weight
``P`` the Riccati solution, the cost

    sum_{k<N} (s_k' Q s_k + u_k' R u_k) + s_N' P s_N  =  s_0' P s_0 + sum_k v_k' (R + Bd' P Bd) v_k

is diagonal in the perturbations ``v`` (well conditioned for OSQP, and
``v = 0``, the LQR, whenever no constraint is active).  The decision vector is
``z = [v_0 .. v_{N-1}, e]`` with one slack ``e >= 0`` [m], the peak cart
excursion beyond the limit over the horizon (the KPI is a peak, not an area);
it minimises the cost above plus ``w2 e^2 + w1 e`` subject to

* ``|u_k| <= u_max`` for ``k = 0..N-1`` (hard),
* ``|x_k| <= x_max + e`` for ``k = 1..N`` (soft; fixing ``e = 0`` makes it hard),
* ``|m_N| <= f |b| u_max / (a - 1)`` (hard, ``f`` = ``recoverable``): the final
  predicted state's unstable mode ``m = w s`` (:func:`unstable_mode`) stays
  where the supply can still catch it, with room left for the LQR's tail.
  Without it a horizon shorter than the recovery parks the cart problem
  beyond the horizon and hands the LQR a pendulum it cannot catch.

All rows are affine in ``s_0`` and ``v``: ``F s_0 + M v``.  Only the bounds
depend on the measured ``s_0``, so the matrices are built and factorised once
and each cycle calls ``update(l=..., u=...)``; OSQP warm-starts from the
previous solution (the problem moved by one control period).
"""
import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

#: Number of states of the cart-pendulum model.
NX = 4


@dataclass
class QPSolution:
    """One solve: the first move, the OSQP status and the effort it took."""

    u0: float           #: first voltage of the plan [V] (NaN unless solved)
    solved: bool        #: OSQP reported ``solved``
    status: str         #: OSQP's status text (``solved``, ``primal infeasible``, ...)
    iterations: int     #: ADMM iterations
    solve_time: float   #: OSQP's own run time [s] (update and solve)
    peak_slack: float   #: largest cart slack of the plan [m] (0 when the soft limit is kept; NaN unless solved)


def prediction(Ad, Bd, K, horizon):
    """``(Fs, Ms)``: the predicted states ``s_0 .. s_N`` as ``Fs s_0 + Ms v``, stacked ((N + 1) 4 rows)."""
    N = int(horizon)
    Phi = Ad - Bd @ K
    powers = [np.eye(NX)]
    for _ in range(N):
        powers.append(Phi @ powers[-1])
    Fs = np.vstack(powers)
    Ms = np.zeros(((N + 1) * NX, N))
    for k in range(1, N + 1):
        for j in range(k):
            Ms[k * NX:(k + 1) * NX, j] = (powers[k - 1 - j] @ Bd).ravel()
    return Fs, Ms


def unstable_mode(Ad, Bd):
    """``(w, a, b)``: left eigenvector ``w`` (4,) of ``Ad``'s unstable eigenvalue ``a > 1`` and ``b = w Bd``.

    The mode ``m = w s`` evolves as ``m+ = a m + b u``: with ``|u| <= V`` it can
    still be brought back only while ``|m| < |b| V / (a - 1)``
    (:mod:`ipb_control.feasibility_bound` uses the same bound).
    """
    values, vectors = np.linalg.eig(Ad.T)
    i = int(np.argmax(np.abs(values)))
    a = float(np.real(values[i]))
    if not (a > 1.0 and abs(np.imag(values[i])) < 1e-12):
        return None
    w = np.real(vectors[:, i])
    return w, a, float(w @ Bd[:, 0])


class MpcQP:
    """The condensed QP of the module docstring for ``(Ad, Bd)`` over ``horizon`` steps.

    Parameters
    ----------
    Ad, Bd : ndarray
        Discrete model, (4, 4) and (4, 1), state [x, theta - pi, x_dot, theta_dot].
    R : float
        Input weight [1/V^2].
    K, P : ndarray
        Discrete LQR gain (1, 4) and Riccati solution (4, 4) of the stage weights ``Q``, ``R``.
    horizon : int
        ``N``, the number of predicted steps.
    u_max : float
        Voltage bound [V] (hard).
    x_max : float
        Cart bound [m] (soft unless ``hard_cart``).
    slack_weights : (float, float)
        ``(w1, w2)``: linear [1/m] and quadratic [1/m^2] slack penalties.
    recoverable : float
        Fraction of the largest recoverable unstable mode the final state may reach (hard; 0 = no
        terminal constraint).
    hard_cart : bool
        Make the cart bound hard (slack fixed at 0): an infeasible start then fails.
    settings : dict
        OSQP settings (``max_iter``, ``eps_abs``, ...), on top of quiet, warm-started defaults.
    """

    def __init__(self, Ad, Bd, R, K, P, horizon, u_max, x_max, slack_weights, recoverable=0.5,
                 hard_cart=False, settings=None):
        import osqp

        N = self.horizon = int(horizon)
        Fs, Ms = prediction(Ad, Bd, K, N)
        Kb = np.kron(np.eye(N), K)                               # -K s_k for k = 0..N-1
        rows_F = [-Kb @ Fs[:N * NX], Fs[NX::NX], Fs[NX::NX]]
        rows_M = [np.eye(N) - Kb @ Ms[:N * NX], Ms[NX::NX], Ms[NX::NX]]
        inf = np.full(N, np.inf)
        lo = [np.full(N, -u_max), -inf, np.full(N, -x_max)]
        hi = [np.full(N, u_max), np.full(N, x_max), inf]
        slack_sign = [np.zeros(N), -np.ones(N), np.ones(N)]      # x_k - e <= x_max, x_k + e >= -x_max
        mode = unstable_mode(Ad, Bd) if recoverable > 0 else None
        if mode is not None:
            w, a, b = mode
            bound = recoverable * abs(b) * u_max / (a - 1.0)
            rows_F.append(w[None, :] @ Fs[N * NX:])
            rows_M.append(w[None, :] @ Ms[N * NX:])
            lo.append([-bound]), hi.append([bound]), slack_sign.append([0.0])
        #: constraint rows as ``F s_0 + M v``: u_0..u_{N-1}, x_1..x_N (twice), the final unstable mode
        self.F, self.M = np.vstack(rows_F), np.vstack(rows_M)
        M, n_rows = self.M, self.M.shape[0]
        self.z = None
        weight = float(R + (Bd.T @ P @ Bd)[0, 0])
        # OSQP minimises 1/2 z'Hz + q'z over z = [v_0 .. v_{N-1}, e]: one slack, the peak excursion
        H = sp.diags(np.concatenate([np.full(N, 2.0 * weight), [2.0 * slack_weights[1]]]), format="csc")
        q = np.concatenate([np.zeros(N), [float(slack_weights[0])]])
        A = sp.vstack([sp.csc_matrix(np.hstack([M, np.concatenate(slack_sign)[:, None]])),
                       sp.hstack([sp.csc_matrix((1, N)), sp.eye(1)])], format="csc")
        self._l0 = np.concatenate([*map(np.asarray, lo), [0.0]])
        self._u0 = np.concatenate([*map(np.asarray, hi), [0.0 if hard_cart else np.inf]])
        self._l, self._u = self._l0.copy(), self._u0.copy()
        self.n_rows = n_rows
        options = {"verbose": False, "warm_starting": True, "polishing": False}
        options.update(settings or {})
        self.solver = osqp.OSQP()
        self.solver.setup(H, q, A, self._l0.copy(), self._u0.copy(), **options)

    def plan(self, state):
        """``(u, x)``: the last solution's voltages u_0..u_{N-1} [V] and cart positions x_1..x_N [m] from ``state``."""
        N = self.horizon
        rows = self.F @ np.asarray(state, dtype=float) + self.M @ self.z[:N]
        return rows[:N], rows[N:2 * N]

    def solve(self, state):
        """Solve from ``state`` (4 finite numbers, upright-error coordinates); see :class:`QPSolution`."""
        s = np.asarray(state, dtype=float)
        offset = self.F @ s
        n = self.n_rows
        self._l[:n] = self._l0[:n] - offset
        self._u[:n] = self._u0[:n] - offset
        self.solver.update(l=self._l, u=self._u)
        result = self.solver.solve(raise_error=False)
        info = result.info
        z = result.x
        solved = info.status == "solved" and z is not None and bool(np.all(np.isfinite(z)))
        if not solved:
            return QPSolution(math.nan, False, str(info.status), int(info.iter), float(info.run_time), math.nan)
        self.z = z
        u0 = float(offset[0] + z[0])  # the first input row is u_0 = -K s_0 + v_0
        return QPSolution(u0, True, "solved", int(info.iter), float(info.run_time), max(float(z[-1]), 0.0))
