"""Nominal refit: the parameters never known exactly, fitted before anything is blamed.

Viscous frictions (pendulum pivot; the cart's, which on a DC-motor rig is
dominated by the back-EMF term), motor gain, the moving mass and the
pendulum's pivot inertia, the pendulum encoder offset and every shooting
segment's initial state are fitted by multiple shooting
(:mod:`.shooting`).  Only what is left after this refit is evidence of
missing physics: an effect a refit absorbs is not one.
"""
import math

import numpy as np

from ..sensors import Encoders
from .shooting import ShootingProblem


def quantisation_rms(rig):
    """RMS encoder quantisation error ``[x m, theta rad]`` of the rig's encoders."""
    return Encoders(rig).noise_rms


def balanced_weights(residual_rms, noise_rms):
    """``1 / sigma`` per signal: the larger of a signal's residual RMS and its noise RMS."""
    return 1.0 / np.maximum(np.asarray(residual_rms, dtype=float), np.asarray(noise_rms, dtype=float))


def segment_length(model):
    """Shooting segment length [s]: about 1.5 small-swing periods, 1 .. 4 s."""
    if model.mode == 2:
        return 2.0
    return float(np.clip(1.5 * model.plant.small_angle_period(), 1.0, 4.0))


def stride_for(rec, max_samples=3000):
    """Residual stride keeping at most ``max_samples`` samples per signal."""
    return max(1, int(math.ceil(rec.t.size / max_samples)))


def refit_nominal(model, rec, noise_rms, max_nfev=25, progress=None, max_passes=4):
    """Refit ``model``'s free parameters on ``rec``.

    The residuals are weighted by ``1 / sigma`` per signal, ``sigma`` the
    larger of the signal's residual RMS and its encoder noise, so x and theta
    count alike whatever their units.  The first pass uses a rough ``sigma``
    (1 % of the signal's spread); each further pass re-weights by the previous
    residual until the weights settle (change < 1.5x).

    Returns
    -------
    fit : ShootingFit
        Of the last pass.
    weights : ndarray (2,)
        The weights of the last pass (balanced to within 1.5x of its
        residual), used for every later comparison so that costs compare and
        a candidate's gain in either signal shows.
    """
    names = list(model.free)
    seg = segment_length(model)
    stride = stride_for(rec)
    rms0 = np.array([np.std(rec.q[:, 0]) * 0.01 + noise_rms[0], np.std(rec.q[:, 1]) * 0.01 + noise_rms[1]])
    weights = balanced_weights(rms0, noise_rms)
    values, states, fit = model.nominal_values(), None, None
    for k in range(max_passes):
        prob = ShootingProblem(model, rec, weights, seg, stride)
        fit = prob.fit(values, names, states=states, max_nfev=max_nfev)
        values, states = fit.values, fit.states
        if progress:
            progress(f"nominal refit pass {k + 1}: {fmt_rms(prob.rms(fit.residual))}")
        new = balanced_weights([_rms(fit.residual[:, 0]), _rms(fit.residual[:, 1])], noise_rms)
        change = np.max(np.abs(np.log(new / weights))[list(model.signals())])
        if change < math.log(1.5) or k == max_passes - 1:
            break
        weights = new
    # The weights the last pass used: its cost is then comparable with every later fit's.
    return fit, weights


def _rms(a):
    return float(np.sqrt(np.mean(np.square(a))))


def fmt_rms(rms):
    """``{"x": .., "theta": ..}`` as a short text."""
    parts = []
    if "x" in rms:
        parts.append(f"x {rms['x'] * 1e3:.3g} mm")
    if "theta" in rms:
        parts.append(f"theta {rms['theta'] * 1e3:.3g} mrad")
    return ", ".join(parts) + " RMS"
