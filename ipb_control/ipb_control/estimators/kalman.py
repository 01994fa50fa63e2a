"""Steady-state discrete Kalman filter on the rig's linearised upright model.

Model
-----
The law's design model (:func:`ipb_control.laws.lqr.design_model`: the rig's
nominal plant linearised at upright at rest, armature voltage in) is
discretised with a zero-order hold at the sample period ``dt``::

    s[k+1] = Ad s[k] + Bd (u[k] + w_u[k]) + Gp w_p[k],   y[k] = C s[k] + v[k]

on the deviation state ``s = [x, theta - pi, x_dot, theta_dot]``; ``u`` is the
voltage that went out last cycle (after the safety envelope), ``y`` the two
encoder positions.  Noises (white, independent):

* ``v``: each encoder's quantisation, uniform over one count, variance
  ``step^2 / 12`` (``step`` = ``2 pi / counts_per_rev`` rad for the pivot,
  ``2 pi r / counts_per_rev`` m for the cart with the cart pulley's radius
  ``r``), unless given explicitly;
* ``w_u`` [V]: the voltage the motor really gets minus the command
  (dead band, motor-constant and friction errors referred to the input);
* ``w_p`` [rad/s^2]: a pivot acceleration disturbance (pivot friction, the
  linearisation's error away from upright), ``Gp`` its zero-order-hold column.

``control.dlqe`` (python-control) returns the predictor gain ``L`` and the
prior covariance ``P``; the filter runs in the *current-estimate* form, one
sample less lag than the predictor: ``M = P C' (C P C' + R)^-1``,
``s[k|k] = s[k|k-1] + M (y[k] - C s[k|k-1])``, ``s[k+1|k] = Ad s[k|k] + Bd u[k]``
(``L = Ad M``, checked in the tests).

Process noise: the lag-against-noise trade-off
----------------------------------------------
The ratio of process to measurement noise sets the filter's bandwidth.  Small
``process_noise_v`` trusts the model: the velocity is smooth (the LQR's
``K_theta_dot`` no longer multiplies one-count steps) but a disturbance the
model does not know (a push, a dead band, a 2x pivot friction) is followed
late.  Large values trust the encoders: faster, noisier, and in the limit the
raw difference again.  docs/control.md has the measured table.

Away from upright
-----------------
The linear model is wrong far from upright (swing-up).  Outside
``band_deg`` of upright the estimate is the filtered difference
(:class:`~ipb_control.estimator.VelocityEstimator`).  On entering the band the
Kalman state is re-initialised from it (positions as measured, rates the
filtered difference's, warm from the samples outside) and the filter takes
over from that sample on.  On leaving it, the filtered difference is primed
with the filter's last rates (it does not run inside the band, which would
cost as much again), so neither hand-over starts from a zero rate.
"""
import math

import numpy as np

from ipb_msgs.contract import wrap_upright_error
from ipb_msgs.errors import IpbError

from ..estimator import VelocityEstimator

#: A filter pole closer than this to the unit circle (a time constant beyond ~30 min at 500 Hz)
#: means the process noise does not reach that mode: (A, G sqrt(Q)) is not stabilisable.
POLE_MARGIN = 1e-6
#: More missed samples than this between two states: re-initialise instead of predicting.
MAX_PREDICT_STEPS = 50


class EstimatorError(IpbError, ValueError):
    """An estimator cannot be designed with the settings given (bad noise, failed Riccati)."""


def quantisation_variances(rig):
    """``(var_x [m^2], var_theta [rad^2])``: one encoder count's uniform variance ``step^2 / 12``."""
    cpr = rig.encoders["counts_per_rev"]
    theta_step = 2.0 * math.pi / cpr
    x_step = theta_step * rig.cart_pulley_radius
    return x_step ** 2 / 12.0, theta_step ** 2 / 12.0


def _nonnegative(name, value):
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise EstimatorError(f"kalman: {name} must be a number, got {value!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise EstimatorError(f"kalman: {name} must be a finite standard deviation >= 0, got {value!r}")
    return value


class KalmanEstimator:
    """Steady-state Kalman filter about upright with a filtered-difference fallback.

    Parameters
    ----------
    process_noise_v : float
        Standard deviation [V] of the input disturbance ``w_u`` per sample.
    pivot_noise : float
        Standard deviation [rad/s^2] of the pivot acceleration disturbance ``w_p``.
    cart_noise_m, angle_noise_rad : float
        Measurement noise standard deviations [m], [rad]; 0 = the encoder's
        quantisation (``step / sqrt(12)``).
    band_deg : float
        The filter runs within this angle from upright [deg]; the filtered
        difference outside.
    cutoff_hz : float
        Cut-off of the fallback filtered difference [Hz].

    Attributes (after :meth:`fit`)
    ------------------------------
    Ad_, Bd_ : ndarray
        The discretised model (4, 4), (4,).
    L_, M_ : ndarray
        Predictor gain (4, 2) of ``control.dlqe`` and the current-estimate gain (4, 2).
    P_ : ndarray
        Prior error covariance (4, 4).
    poles_ : ndarray
        Eigenvalues of ``Ad - L C`` (the estimator's poles, inside the unit circle).
    measurement_variances_ : tuple
        ``(var_x, var_theta)`` used [m^2, rad^2].
    """

    name = "kalman"

    def __init__(self, process_noise_v=0.5, pivot_noise=0.1, cart_noise_m=0.0, angle_noise_rad=0.0,
                 band_deg=20.0, cutoff_hz=80.0):
        self.process_noise_v = process_noise_v
        self.pivot_noise = pivot_noise
        self.cart_noise_m = cart_noise_m
        self.angle_noise_rad = angle_noise_rad
        self.band_deg = band_deg
        self.cutoff_hz = cutoff_hz

    def fit(self, rig, dt):
        """Design the filter for ``rig`` at sample period ``dt`` [s]; returns self.

        Raises :class:`EstimatorError` for a negative or non-finite noise, a
        band outside (0, 180] deg, or a Riccati equation python-control cannot
        solve (model not detectable / noise not stabilising).
        """
        import control

        from ..laws.lqr import design_model

        sw = _nonnegative("process_noise_v", self.process_noise_v)
        sp = _nonnegative("pivot_noise", self.pivot_noise)
        sx = _nonnegative("cart_noise_m", self.cart_noise_m)
        sa = _nonnegative("angle_noise_rad", self.angle_noise_rad)
        band = float(self.band_deg)
        if not 0 < band <= 180:
            raise EstimatorError(f"kalman: band_deg must be in (0, 180], got {self.band_deg!r}")
        if not (dt > 0 and math.isfinite(dt)):
            raise EstimatorError(f"kalman: sample period must be positive, got {dt!r}")
        qx, qa = quantisation_variances(rig)
        var = (sx * sx if sx > 0 else qx, sa * sa if sa > 0 else qa)
        A, B = design_model(rig)
        C = np.eye(2, 4)
        sysd = control.c2d(control.ss(A, B, C, np.zeros((2, 1))), dt, "zoh")
        Ad, Bd = np.asarray(sysd.A), np.asarray(sysd.B).reshape(4, 1)
        Gp = np.array([[0.0], [0.5 * dt * dt], [0.0], [dt]])
        G = np.hstack([Bd, Gp])
        QN = np.diag([sw * sw, sp * sp])
        RN = np.diag(var)
        try:
            L, P, E = control.dlqe(Ad, G, C, QN, RN)
        except Exception as exc:  # python-control raises several types for an unsolvable Riccati
            raise EstimatorError(f"kalman: design failed (process noise {sw:g} V, {sp:g} rad/s^2): "
                                 f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}") from None
        L, P, E = np.asarray(L, dtype=float), np.asarray(P, dtype=float), np.asarray(E)
        if not np.all(np.isfinite(L)):
            raise EstimatorError("kalman: design gave a non-finite gain")
        if np.max(np.abs(E)) > 1.0 - POLE_MARGIN:
            raise EstimatorError(f"kalman: the noise does not stabilise the filter (a pole at |z| = "
                                 f"1 - {1.0 - np.max(np.abs(E)):.2g}: no process noise reaches a mode)")
        M = P @ C.T @ np.linalg.inv(C @ P @ C.T + RN)
        self.Ad_, self.Bd_, self.L_, self.M_, self.P_, self.poles_ = Ad, Bd.reshape(4), L, M, P, E
        self.measurement_variances_ = var
        self.dt_ = float(dt)
        # One sample as s <- Phi s + Gamma u_prev + M y (the current-estimate update, precomputed),
        # rows of plain floats: numpy's per-call overhead on 4-vectors was most of the cost.
        ImC = np.eye(4) - M @ C
        phi, gamma = ImC @ Ad, ImC @ Bd.reshape(4)
        self._rows = tuple((*map(float, phi[i]), float(gamma[i]), float(M[i, 0]), float(M[i, 1]))
                           for i in range(4))
        self._predict_rows = tuple((*map(float, Ad[i]), float(Bd[i, 0])) for i in range(4))
        self._band = math.radians(band)
        self.fallback_ = VelocityEstimator(self.cutoff_hz)
        self.reset()
        return self

    def reset(self):
        """Forget the state (next sample inside the band re-initialises it)."""
        self.fallback_.reset()
        self._s = None  # posterior [x, phi, x_dot, theta_dot]
        self._t = self._y = None  # stamp [s] and measured [x, theta] of the last sample
        #: True while the last estimate came from the Kalman filter (inside the band).
        self.active = False

    def update(self, t, position, velocity, u_previous=0.0):
        """State ``[x, theta, x_dot, theta_dot]`` for the sample at stamp ``t`` [s].

        ``u_previous`` [V] is the voltage commanded after the previous sample
        (what the motor got since then).
        """
        x, theta = float(position[0]), float(position[1])
        phi = wrap_upright_error(theta)
        if abs(phi) > self._band:
            self._leave()
            self._t = t
            return self.fallback_.update(t, position, velocity)
        if self.active and t >= self._t:
            steps = int(round((t - self._t) / self.dt_))
            if steps == 0:  # the same stamp again: nothing new
                return self._output(theta, phi)
            if steps <= MAX_PREDICT_STEPS:
                s0, s1, s2, s3 = self._s
                u = float(u_previous) if math.isfinite(u_previous) else 0.0
                for _ in range(steps - 1):  # samples missed: predict with the held command
                    s0, s1, s2, s3 = [a0 * s0 + a1 * s1 + a2 * s2 + a3 * s3 + b * u
                                      for a0, a1, a2, a3, b in self._predict_rows]
                self._s = [p0 * s0 + p1 * s1 + p2 * s2 + p3 * s3 + g * u + m0 * x + m1 * phi
                           for p0, p1, p2, p3, g, m0, m1 in self._rows]
                self._t, self._y = t, (x, theta)
                return self._output(theta, phi)
        # Entering the band, a restart or a long gap: positions as measured, rates from the fallback.
        self._leave()
        fd = self.fallback_.update(t, position, velocity)
        self._s = [x, phi, float(fd[2]), float(fd[3])]
        self._t, self._y, self.active = t, (x, theta), True
        return self._output(theta, phi)

    def _leave(self):
        """Hand the rates over to the fallback (it did not run inside the band)."""
        if self.active:
            self.fallback_.prime(self._t, self._y, self._s[2:])
        self._s, self.active = None, False

    def _output(self, theta, phi):
        s0, s1, s2, s3 = self._s
        # theta keeps the measurement's turn count: measured angle + (estimated - measured deviation)
        return np.array([s0, theta + (s1 - phi), s2, s3])

    def describe(self):
        """One line: noises and the slowest estimator pole."""
        return (f"kalman (process {self.process_noise_v:g} V, pivot {self.pivot_noise:g} rad/s^2, "
                f"band {self.band_deg:g} deg, slowest pole |z| = {np.max(np.abs(self.poles_)):.4f})")
