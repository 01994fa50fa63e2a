"""How little cart travel can any controller get away with?  A linear programme.

The KPI that decides the motor search is the peak cart excursion from a
lean of ``theta0``.  Tuning a law can only move it toward a floor set by
physics; this module computes that floor for a rig, so the search can tell
"the tuning is not good enough" from "no controller can do it".

Problem
-------
On the rig's voltage-input model linearised at upright (the LQR design
model, :func:`ipb_control.laws.lqr.design_model`), with the voltage held
for ``dt`` seconds at a time (the control loop's zero-order hold) and
bounded by the supply, ``|u_k| <= V``, find the input sequence that
minimises ``X = max_k |x_k|`` over a horizon ``T``, starting at rest at
``theta0`` from upright.  Two terminal conditions:

``recoverable`` (a lower bound)
    Only ask that the pendulum's unstable mode can still be caught at
    ``T``.  With ``w = l . s`` for the left eigenvector ``l`` of the
    unstable eigenvalue ``lambda > 0``, the discrete mode obeys
    ``w+ = a w + b u`` with ``a = exp(lambda dt) > 1``; it stays bounded
    for some ``|u| <= V`` only if ``|w| <= |b| V / (a - 1)``.  Every
    trajectory that stabilises the pendulum satisfies this and
    ``|x_k| <= X`` on ``[0, T]``, so the optimum is a lower bound on the
    cart excursion of **every** controller (linear model, this input hold).
``rest``
    End upright at rest (``theta = theta_dot = x_dot = 0``, ``x`` free).
    That is an equilibrium, so the optimum is achieved by an actual input
    (open loop): an upper bound on the floor.  The two agree to < 0.1 mm
    on the rigs of the motor search, so the floor is known, not guessed.

With no voltage limit the floor tends to the kinematic one of
:func:`kinematic_cart_travel`: ``theta0 J / (m l)``.
"""
import math
from dataclasses import dataclass

import numpy as np

from .laws.lqr import design_model
from ipb_msgs.errors import IpbError


class BoundError(IpbError, ValueError):
    """Bad arguments for the cart-travel bound."""


@dataclass
class CartTravelBound:
    """Result of :func:`min_cart_travel` (SI units)."""

    theta0_deg: float
    voltage_v: float
    terminal: str
    peak_cart_m: float        #: optimal max |x| [m]; None when no input within the supply catches the pendulum
    peak_speed_mps: float     #: max |x_dot| of the optimal trajectory [m/s] (None if infeasible)
    t: np.ndarray             #: sample times [s]
    u: np.ndarray             #: optimal voltage sequence [V] (held over [t_k, t_k + dt))
    state: np.ndarray         #: linear-model trajectory [x, theta - pi, x_dot, theta_dot], (n + 1, 4)

    @property
    def feasible(self):
        return self.peak_cart_m is not None


def kinematic_cart_travel(rig, theta0_deg):
    """Cart travel [m] needed with unlimited force: ``theta0 J / (m l)``, linear, no friction.

    The pendulum at upright obeys ``J phi'' = m g l phi - m l x''`` whatever
    drives the cart.  Its unstable mode ``w = phi + (m l / J) x`` plus
    ``phi' / omega0`` stays bounded only if ``phi0 = (m l / J) omega0
    int_0^inf exp(-omega0 t) x(t) dt``: an exponentially weighted mean of
    ``x`` must equal ``phi0 J / (m l)``, so ``max |x|`` is at least that.
    ``J`` is the inertia about the pivot.
    """
    p = rig.pendulum
    if p is None:
        raise BoundError(f"rig {rig.name} has no pendulum")
    m, l = p["mass"], p["com_distance"]
    J = p["inertia_com"] + m * l * l
    return abs(math.radians(theta0_deg)) * J / (m * l)


def _discretize(A, B, dt):
    from scipy.linalg import expm

    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = A * dt, B * dt
    E = expm(M)
    return E[:n, :n], E[:n, n:]


def min_cart_travel(rig, theta0_deg, dt=0.005, horizon=2.5, terminal="recoverable", speed_limit=None,
                    voltage_limit=None):
    """Minimum peak cart excursion from rest at ``theta0_deg`` (see the module docstring).

    Parameters
    ----------
    rig : Rig
        Rig with a DC motor (its ``voltage_limit`` is the supply).
    theta0_deg : float
        Initial deviation from upright [deg].
    dt : float
        Input hold [s] (5 ms changes the result by < 0.1 mm against 2 ms).
    horizon : float
        ``T`` [s].
    terminal : str
        ``recoverable`` (lower bound) or ``rest`` (achievable).
    speed_limit : float, optional
        Also require ``|x_dot| <= speed_limit`` [m/s] (an encoder's counting limit).
    voltage_limit : float, optional
        Supply [V] instead of the rig's.

    Returns
    -------
    CartTravelBound
    """
    if terminal not in ("recoverable", "rest"):
        raise BoundError(f"terminal must be recoverable or rest, got {terminal!r}")
    if not (dt > 0 and horizon > 2 * dt):
        raise BoundError("need dt > 0 and horizon > 2 dt")
    if rig.actuator is None or rig.actuator["type"] != "dc_motor":
        raise BoundError(f"rig {rig.name}: the bound needs a dc_motor actuator")
    from scipy.optimize import linprog

    V = float(rig.actuator["voltage_limit"] if voltage_limit is None else voltage_limit)
    A, B = design_model(rig)
    Ad, Bd = _discretize(A, B, dt)
    n = int(round(horizon / dt))
    s0 = np.array([0.0, math.radians(theta0_deg), 0.0, 0.0])
    free = np.empty((n + 1, 4))
    impulse = np.empty((n, 4))  # Ad^m Bd
    free[0], impulse[0] = s0, Bd[:, 0]
    for k in range(1, n + 1):
        free[k] = Ad @ free[k - 1]
        if k < n:
            impulse[k] = Ad @ impulse[k - 1]
    # state_k = free_k + sum_{j<k} impulse[k-1-j] u_j: G[k, i, j]
    idx = np.arange(n + 1)[:, None] - 1 - np.arange(n)[None, :]
    G = np.where((idx >= 0)[:, :, None], impulse[np.clip(idx, 0, None)], 0.0).transpose(0, 2, 1)
    rows, rhs = [], []

    def bound_abs(g, f, limit, on_x):  # |g u + f| <= limit (+ X when on_x)
        extra = -np.ones((g.shape[0], 1)) if on_x else np.zeros((g.shape[0], 1))
        rows.extend([np.hstack([g, extra]), np.hstack([-g, extra])])
        rhs.extend([limit - f, limit + f])

    bound_abs(G[1:, 0, :], free[1:, 0], 0.0, True)
    if speed_limit is not None:
        bound_abs(G[1:, 2, :], free[1:, 2], float(speed_limit), False)
    a_eq = b_eq = None
    if terminal == "rest":
        a_eq = np.hstack([G[n, 1:, :], np.zeros((3, 1))])
        b_eq = -free[n, 1:]
    else:
        lam, left = np.linalg.eig(A.T)
        i = int(np.argmax(lam.real))
        mode, growth = left[:, i].real, math.exp(lam[i].real * dt)
        catch = abs(float(mode @ Bd[:, 0])) * V / (growth - 1.0)
        bound_abs((mode @ G[n])[None, :], np.array([mode @ free[n]]), catch, False)
    cost = np.zeros(n + 1)
    cost[-1] = 1.0
    res = linprog(cost, A_ub=np.vstack(rows), b_ub=np.concatenate(rhs), A_eq=a_eq, b_eq=b_eq,
                  bounds=[(-V, V)] * n + [(0.0, None)], method="highs")
    t = np.arange(n + 1) * dt
    if res.status == 2:  # infeasible: no input within the supply catches the pendulum
        return CartTravelBound(theta0_deg, V, terminal, None, None, t, np.zeros(n), free)
    if res.status != 0:
        raise BoundError(f"linear programme failed: {res.message}")
    u = res.x[:n]
    state = free + G @ u
    return CartTravelBound(theta0_deg, V, terminal, float(np.max(np.abs(state[:, 0]))),
                           float(np.max(np.abs(state[:, 2]))), t, u, state)
