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


#: A recording is treated as balancing (closed loop about upright) when at least this share of
#: its samples is within ``UPRIGHT_BAND`` of upright.
UPRIGHT_SHARE = 0.1
UPRIGHT_BAND = math.radians(30.0)
#: Shortest shooting segment [s].
MIN_SEGMENT_S = 0.1


def upright_share(rec):
    """Share of the samples with the pendulum within ``UPRIGHT_BAND`` of upright."""
    dev = np.abs((rec.q[:, 1] - math.pi + math.pi) % (2 * math.pi) - math.pi)
    return float(np.mean(dev < UPRIGHT_BAND))


def unstable_time_constant(model):
    """``1 / lambda_max`` [s] of the upright linearisation's fastest unstable pole (inf if none)."""
    A, _ = model.plant.linearize()
    lam = float(np.max(np.real(np.linalg.eigvals(A))))
    return 1.0 / lam if lam > 1e-9 else math.inf


def segment_length(model, rec=None):
    """Shooting segment length [s].

    Swinging (hanging) recordings: about 1.5 small-swing periods, 1 .. 4 s,
    so slow effects (the decay of a swing) show within a segment.  A
    recording that balances the pendulum (``rec`` spends at least
    ``UPRIGHT_SHARE`` of its samples within 30 deg of upright) is unstable
    open loop: a model error or a state error grows as ``exp(t / tau)``,
    ``tau = 1 / lambda_max`` of the upright linearisation (0.22 s on the
    ``upgraded`` rig), so a segment is one ``tau`` long (a prediction error
    at most ``e`` times its start) and never shorter than ``MIN_SEGMENT_S``.
    """
    if model.mode == 2:
        return 2.0
    swing = float(np.clip(1.5 * model.plant.small_angle_period(), 1.0, 4.0))
    if rec is not None and upright_share(rec) >= UPRIGHT_SHARE:
        return float(np.clip(unstable_time_constant(model), MIN_SEGMENT_S, swing))
    return swing


def stride_for(rec, max_samples=3000):
    """Residual stride keeping at most ``max_samples`` samples per signal."""
    return max(1, int(math.ceil(rec.t.size / max_samples)))


#: A nominal parameter is *undetermined* by a recording when its standard error (Jacobian
#: covariance, inflated by the square root of the residual's autocorrelation time) exceeds
#: this share of its rig value; it is then held at the rig value.
MAX_RELATIVE_STDERR = 0.25


def undetermined(fit, model, rig_values):
    """``{name: reason}`` of the fitted nominal parameters the recording cannot determine.

    The encoder offset (rig value 0) is judged against 1 mrad instead.
    """
    from .candidates import autocorrelation_time
    sig = model.signals()
    tau = float(np.mean([autocorrelation_time(fit.residual[:, s]) for s in sig]))
    out = {}
    for name, se in fit.stderr.items():
        ref = abs(rig_values[name]) if rig_values[name] != 0 else 1e-3
        rel = se * math.sqrt(tau) / ref
        if not np.isfinite(rel) or rel > MAX_RELATIVE_STDERR:
            out[name] = (f"the recording does not determine it (standard error {100 * rel:.0f} % of "
                         f"its rig value {rig_values[name]:.4g} {model.free[name].unit}); held at "
                         f"the rig value")
    return out


def refit_nominal(model, rec, noise_rms, max_nfev=25, progress=None, max_passes=4):
    """Refit ``model``'s free parameters on ``rec``.

    The residuals are weighted by ``1 / sigma`` per signal, ``sigma`` the
    larger of the signal's residual RMS and its encoder noise, so x and theta
    count alike whatever their units.  The first pass uses a rough ``sigma``
    (1 % of the signal's spread); each further pass re-weights by the previous
    residual until the weights settle (change < 1.5x).

    After the first pass the parameters the recording does not determine
    (:func:`undetermined`) are put back to their rig values and held there
    for every later pass (and every candidate fit); they are listed in the
    returned fit's ``held``.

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
    rig_values = model.nominal_values()
    seg = segment_length(model, rec)
    stride = stride_for(rec)
    rms0 = np.array([np.std(rec.q[:, 0]) * 0.01 + noise_rms[0], np.std(rec.q[:, 1]) * 0.01 + noise_rms[1]])
    weights = balanced_weights(rms0, noise_rms)
    values, states, fit = dict(rig_values), None, None
    held = {}
    for k in range(max_passes + 1):
        prob = ShootingProblem(model, rec, weights, seg, stride)
        fit = prob.fit(values, names, states=states, max_nfev=max_nfev)
        values, states = fit.values, fit.states
        if progress:
            progress(f"nominal refit pass {k + 1}: {fmt_rms(prob.rms(fit.residual))}")
        if k == 0:
            held = undetermined(fit, model, rig_values)
            if held:
                for name, why in held.items():
                    values[name] = rig_values[name]
                    if progress:
                        progress(f"  {name}: {why}")
                names = [n for n in names if n not in held]
                states = None
                continue
        new = balanced_weights([_rms(fit.residual[:, 0]), _rms(fit.residual[:, 1])], noise_rms)
        change = np.max(np.abs(np.log(new / weights))[list(model.signals())])
        if change < math.log(1.5) or k >= max_passes - 1:
            break
        weights = new
    fit.held = held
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
