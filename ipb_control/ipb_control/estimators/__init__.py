"""State estimators of the controller, selected by name (``estimator:=...``).

=======================  ==========================================================
name                     estimator
=======================  ==========================================================
``filtered_difference``  :class:`ipb_control.estimator.VelocityEstimator`: measured
                         positions, a low-passed difference for the rates (no model)
``kalman``               :class:`~ipb_control.estimators.kalman.KalmanEstimator`:
                         steady-state Kalman filter on the upright model, the
                         filtered difference away from upright
=======================  ==========================================================

Both have ``reset()``, ``update(t, position, velocity, u_previous)`` returning
``[x, theta, x_dot, theta_dot]`` and ``describe()``.
"""
from ..estimator import VelocityEstimator
from .kalman import EstimatorError, KalmanEstimator

ESTIMATOR_NAMES = ("filtered_difference", "kalman")

#: Settings of ``kalman`` the controller node exposes as ``estimator_<key>``.
KALMAN_OPTIONS = ("process_noise_v", "pivot_noise", "cart_noise_m", "angle_noise_rad", "band_deg")


def make_estimator(name, rig, rate, cutoff_hz=80.0, options=None):
    """The estimator called ``name`` designed for ``rig`` at ``rate`` [Hz].

    ``options`` are :class:`KalmanEstimator` settings (ignored by
    ``filtered_difference``).  Raises :class:`EstimatorError` for an unknown
    name, an unknown option or a failed design.
    """
    options = dict(options or {})
    if name == "filtered_difference":
        try:
            return VelocityEstimator(cutoff_hz)
        except ValueError as exc:
            raise EstimatorError(str(exc)) from None
    if name == "kalman":
        unknown = sorted(set(options) - set(KALMAN_OPTIONS))
        if unknown:
            raise EstimatorError(f"kalman: unknown option {unknown[0]!r} (known: {', '.join(KALMAN_OPTIONS)})")
        return KalmanEstimator(cutoff_hz=cutoff_hz, **options).fit(rig, 1.0 / float(rate))
    raise EstimatorError(f"estimator must be one of {', '.join(ESTIMATOR_NAMES)}, got {name!r}")


__all__ = ["ESTIMATOR_NAMES", "KALMAN_OPTIONS", "EstimatorError", "KalmanEstimator", "VelocityEstimator",
           "make_estimator"]
