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


def refit_nominal(model, rec, noise_rms, max_nfev=25, progress=None):
    """Refit ``model``'s free parameters on ``rec``.

    Two passes: the first with the residuals weighted by the encoder noise,
    the second with weights balanced so x and theta count alike (each signal
    scaled by its first-pass residual RMS).

    Returns
    -------
    fit : ShootingFit
        Of the second pass.
    weights : ndarray (2,)
        The balanced weights, to be used for every later comparison.
    """
    names = list(model.free)
    seg = segment_length(model)
    stride = stride_for(rec)
    rms0 = np.array([np.std(rec.q[:, 0]) * 0.01 + noise_rms[0], np.std(rec.q[:, 1]) * 0.01 + noise_rms[1]])
    weights = balanced_weights(rms0, noise_rms)
    prob = ShootingProblem(model, rec, weights, seg, stride)
    values = model.nominal_values()
    first = prob.fit(values, names, max_nfev=max_nfev)
    if progress:
        progress(f"nominal refit pass 1: {fmt_rms(prob.rms(first.residual))}")
    rms1 = [_rms(first.residual[:, 0]), _rms(first.residual[:, 1])]
    weights = balanced_weights(rms1, noise_rms)
    prob = ShootingProblem(model, rec, weights, seg, stride)
    second = prob.fit(first.values, names, states=first.states, max_nfev=max_nfev)
    if progress:
        progress(f"nominal refit pass 2: {fmt_rms(prob.rms(second.residual))}")
    return second, weights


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
