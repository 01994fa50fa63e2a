"""The unexplained generalised force (cart force, pivot torque) over time, by inverse dynamics.

After the nominal refit (and any catalogue findings), the force the model
misses is what it would take to move the model along the measured
trajectory::

    [F_res, tau_res]^T = M(theta) (q''_measured - q''_model(q, q', u))

``M(theta) = [[M + m, m l cos theta], [m l cos theta, J]]`` the mass matrix
of :mod:`ipb_sim.dynamics` at the refit's moving mass and pivot inertia,
``q''_model`` the accelerations the fitted model gives at the measured state
and the input as the plant sees it (the fitted input transforms applied).
The measured accelerations come from a Savitzky-Golay filter (cubic,
``window_s`` wide) of the measured positions (the refit encoder offset
removed).  The filter's second derivative of a position is a weighted mean
of the *true* acceleration over the window, with the kernel ``g`` whose
second difference is the filter's weights (:func:`acceleration_kernel`, a
smooth bump of unit sum).  The model's accelerations are evaluated at the
positions, rates and input averaged with the same ``g``: for the model's
terms that are linear in them (motor, back-EMF, viscous friction; the
thesis cart's back-EMF damping is ~3000 N s/m) that is exactly ``g *`` the
model's acceleration, so both sides of the difference carry the same
low-pass (averaging twice, or with the position filter, leaves a bias at
every voltage step).  The
regression's library columns are smoothed by ``g`` too (:func:`smooth`).

Uncertainty: the encoder quantisation noise (RMS ``sigma_q`` per signal)
through the filter's second-derivative weights ``h``,
``sigma_a = sigma_q * ||h||``, then through the mass matrix (the two
coordinates' filter noises are independent).  It is the per-sample 1-sigma
of the estimate; neighbouring samples share the window, so the estimate's
autocorrelation time is about the window length.  The refit parameters'
own uncertainty is not included (it moves the estimate by a multiple of the
nominal features, which :mod:`.sparse_fit` projects out).

Why inverse dynamics rather than smooth additive inputs fitted in the
shooting problem: it is linear (one pass, no fit), it needs no new plant
input channel, and its error on the suite's known terms is small (see
``benchmarks/diagnose_discover_score.py --force-error``, docs/diagnose.md).
"""
from dataclasses import dataclass

import numpy as np
from scipy.ndimage import convolve1d
from scipy.signal import savgol_coeffs, savgol_filter

from ...dynamics import CART_FIXED, CART_ONLY
from ..errors import DiagnoseError

#: Savitzky-Golay window [s] of the states and accelerations (chosen on the known cases, docs/diagnose.md).
WINDOW_S = 0.2
POLYORDER = 3


@dataclass
class ForceEstimate:
    """Residual generalised forces and the smoothed states they were computed at.

    Arrays have one entry per sample; ``F`` [N], ``tau`` [N m] and their
    1-sigma ``sigma_F``, ``sigma_tau``; ``states`` (n, 6) is
    ``[x, theta, x', theta', x'', theta'']`` (SI); ``u`` the input as the
    plant sees it; ``valid`` is False within a window of either end;
    ``model_acc`` the fitted model's accelerations (smoothed like the
    measured ones, but free of their noise: the regression uses them as the
    inertia features, so the target's noise is not also in a column).
    """

    t: np.ndarray
    F: np.ndarray
    tau: np.ndarray
    sigma_F: np.ndarray
    sigma_tau: np.ndarray
    states: np.ndarray
    u: np.ndarray
    valid: np.ndarray
    mode: int
    window: int
    model_acc: np.ndarray = None  # (n, 2) the fitted model's [x'', theta''] at the averaged states
    averaged: np.ndarray = None   # (n, 4) [x, theta, x', theta'] averaged with the acceleration kernel
    u_averaged: np.ndarray = None  # the input averaged with the acceleration kernel

    def coordinates(self):
        """Which of ``"cart"``, ``"pivot"`` this rig moves."""
        if self.mode == CART_FIXED:
            return ("pivot",)
        if self.mode == CART_ONLY:
            return ("cart",)
        return ("cart", "pivot")

    def signal(self, on):
        """``(estimate, sigma)`` of the force ``on`` the cart or the pivot."""
        return (self.F, self.sigma_F) if on == "cart" else (self.tau, self.sigma_tau)


def window_samples(dt, window_s=WINDOW_S):
    """Odd Savitzky-Golay window length [samples] for ``window_s`` at sample interval ``dt``."""
    return max(POLYORDER + 4, int(round(window_s / dt)) | 1)


def acceleration_kernel(window):
    """Kernel ``g`` (``window - 2`` samples, unit sum) with ``SG''(x) = g * x''`` for the cubic filter.

    The second-derivative weights ``h`` of the Savitzky-Golay filter are the
    second difference of ``g`` (over ``dt^2``), so ``g`` is their double
    cumulative sum; it does not depend on ``dt``.
    """
    h = savgol_coeffs(window, POLYORDER, deriv=2, delta=1.0, use="conv")
    g = np.cumsum(np.cumsum(h))[:-2]
    return g / g.sum()


def smooth(a, window):
    """``a`` (n,) or (n, k) averaged with :func:`acceleration_kernel` (what the filter does to a force)."""
    return convolve1d(np.asarray(a, dtype=float), acceleration_kernel(window), axis=0, mode="nearest")


def estimate(score, rec, noise_rms, window_s=WINDOW_S):
    """:class:`ForceEstimate` of the force fitted model ``score`` misses on recording ``rec``.

    Parameters
    ----------
    score : candidates.Score
        The nominal refit or the model with the catalogue findings.
    rec : Recording
        The whole recording (the fit part is ``rec.slice(0, cut)``).
    noise_rms : sequence of 2 floats
        Encoder quantisation RMS of [x m, theta rad].
    window_s : float
        Savitzky-Golay window [s].
    """
    model = score.model
    if model.plant.compliant:
        raise DiagnoseError("the force estimate needs a rigid drive (a compliant belt was found)")
    params, core, offset, transforms = model.arrays(score.values)
    n = rec.t.size
    dt = float((rec.t[-1] - rec.t[0]) / (n - 1))
    win = window_samples(dt, window_s)
    if win >= n:
        raise DiagnoseError(f"{n} samples are too few for a {window_s} s filter window")
    q = rec.q.astype(float).copy()
    q[:, 1] -= offset
    pos = savgol_filter(q, win, POLYORDER, axis=0)
    vel = savgol_filter(q, win, POLYORDER, deriv=1, delta=dt, axis=0)
    acc = savgol_filter(q, win, POLYORDER, deriv=2, delta=dt, axis=0)
    mode = model.mode
    if mode == CART_FIXED:
        pos[:, 0] = vel[:, 0] = acc[:, 0] = 0.0
    if mode == CART_ONLY:
        pos[:, 1] = vel[:, 1] = acc[:, 1] = 0.0
    u = model.input_for(rec.t, np.asarray(rec.u, dtype=float).copy(), transforms)
    # The model's accelerations at states and input averaged with the acceleration kernel g, so
    # that (for the terms linear in them: motor, back-EMF, viscous friction) they equal g * (the
    # model's acceleration along the trajectory), which is what SG''(x) = g * x'' is compared with.
    pos_g = smooth(q, win)
    vel_g = np.gradient(pos_g, dt, axis=0)
    # u[k] is held on [t_k, t_k+1): around the sample instant t_k the held input is u[k-1] for
    # the half sample before and u[k] for the half after (without this the estimate lags 1 ms).
    u_g = smooth(np.concatenate([u[:1], 0.5 * (u[1:] + u[:-1])]), win)
    if mode == CART_FIXED:
        pos_g[:, 0] = vel_g[:, 0] = 0.0
    if mode == CART_ONLY:
        pos_g[:, 1] = vel_g[:, 1] = 0.0
    rhs = model.plant._rhs
    a_model = np.empty((n, 2))
    for k in range(n):
        s = np.array([pos_g[k, 0], pos_g[k, 1], vel_g[k, 0], vel_g[k, 1]])
        a_model[k] = np.asarray(rhs(s, float(u_g[k]), params, core))[2:4]
    d = acc - a_model
    M, m, l, J = core[0], core[1], core[2], core[3]
    mlc = m * l * np.cos(pos_g[:, 1])
    h2 = savgol_coeffs(win, POLYORDER, deriv=2, delta=dt)
    sig_a = np.asarray(noise_rms, dtype=float) * float(np.sqrt(np.sum(h2 ** 2)))
    if mode == CART_ONLY:
        F, tau = M * d[:, 0], np.zeros(n)
        sF, st = np.full(n, M * sig_a[0]), np.zeros(n)
    elif mode == CART_FIXED:
        F, tau = np.zeros(n), J * d[:, 1]
        sF, st = np.zeros(n), np.full(n, J * sig_a[1])
    else:
        F = (M + m) * d[:, 0] + mlc * d[:, 1]
        tau = mlc * d[:, 0] + J * d[:, 1]
        sF = np.hypot((M + m) * sig_a[0], mlc * sig_a[1])
        st = np.hypot(mlc * sig_a[0], J * sig_a[1])
    valid = np.ones(n, dtype=bool)
    valid[:win] = valid[-win:] = False
    states = np.column_stack([pos, vel, acc])
    return ForceEstimate(rec.t.copy(), F, tau, sF, st, states, u, valid, mode, win, a_model,
                         np.column_stack([pos_g, vel_g]), u_g)


def true_forces(terms, states, u):
    """``(F, tau)`` arrays of ``terms`` (Term instances) at true ``states`` (n, >=4) and input ``u``.

    For checking an estimate against a simulation whose hidden terms are known.
    """
    p = np.array([v for t in terms for v in t.param_values()], dtype=float)
    F, tau = np.zeros(len(states)), np.zeros(len(states))
    for k, s in enumerate(states):
        i = 0
        for term in terms:
            f, g = term.force(s[0], s[1], s[2], s[3], float(u[k]), p, i)
            F[k] += f
            tau[k] += g
            i += len(term.param_names)
    return F, tau
