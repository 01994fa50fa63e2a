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


#: Longest interval between residual samples [s] (cost stays linear in the recording length).
MAX_RESIDUAL_INTERVAL_S = 0.01


def stride_for(rec, max_samples=3000):
    """Residual stride: at most ``max_samples`` samples per signal, but samples at least every 10 ms.

    Below ~30 s at 500 Hz the first limit decides; longer recordings keep a
    sample every ``MAX_RESIDUAL_INTERVAL_S`` (so the cost grows linearly
    with the length instead of the residual thinning out).
    """
    by_count = int(math.ceil(rec.t.size / max_samples))
    by_time = int(math.ceil(MAX_RESIDUAL_INTERVAL_S / rec.dt - 1e-9))
    return max(1, min(by_count, by_time))


#: A nominal parameter is *undetermined* by a recording when its standard error (Jacobian
#: covariance at the fitted point, scaled by the fit's residual variance) exceeds this share of
#: its rig value; the worst such parameter is held at its rig value and the refit repeated.
MAX_RELATIVE_STDERR = 0.25
#: At most this many nominal parameters are held.
MAX_HELD = 3


def relative_stderr(fit, rig_values):
    """``{name: standard error / |rig value|}`` of the fitted nominal parameters.

    The encoder offset (rig value 0) is judged against 1 mrad instead.
    """
    out = {}
    for name, se in fit.stderr.items():
        ref = abs(rig_values[name]) if rig_values[name] != 0 else 1e-3
        rel = se / ref
        out[name] = float(rel) if np.isfinite(rel) else math.inf
    return out


def worst_undetermined(fit, model, rig_values):
    """``(name, reason)`` of the least determined nominal parameter beyond the limit, or ``None``.

    A balancing run, for one, fixes the cart's acceleration per volt (motor
    gain over moving mass) well but their common scale only through the
    pendulum's small reaction on the cart: with a pendulum friction the
    nominal model lacks, the refit then trades both up by orders of
    magnitude.  Holding the worst one at the rig value makes the rest
    well posed.
    """
    from .guards import on_bound
    rel = relative_stderr(fit, rig_values)
    # A parameter on a bound is not held: a bound reached is the refit's failure, which the
    # guard reports (issue 10: the torque constant driven to 1e-9 N m/A).
    bad = {k: v for k, v in rel.items() if v > MAX_RELATIVE_STDERR
           and not on_bound(fit.values[k], model.free[k])}
    if not bad:
        return None
    name = max(bad, key=bad.get)
    unit = model.free[name].unit
    return name, (f"the recording does not determine it (standard error {100 * bad[name]:.0f} % of its rig "
                  f"value {rig_values[name]:.4g} {unit} at the refit point {fit.values[name]:.4g} {unit}); "
                  f"held at the rig value")


def refit_nominal(model, rec, noise_rms, max_nfev=25, progress=None, max_passes=4):
    """Refit ``model``'s free parameters on ``rec``.

    The residuals are weighted by ``1 / sigma`` per signal, ``sigma`` the
    larger of the signal's residual RMS and its encoder noise, so x and theta
    count alike whatever their units.  The first pass uses a rough ``sigma``
    (1 % of the signal's spread); each further pass re-weights by the previous
    residual until the weights settle (change < 1.5x).

    Well-posedness: after a pass, a parameter the recording does not
    determine (:func:`worst_undetermined`) is put back to its rig value and
    held there for every later pass (and every candidate fit), and the pass
    is repeated from the rig values; at most ``MAX_HELD`` are held.  They are
    listed in the returned fit's ``held`` ({name: reason}).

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
    k = 0
    while True:
        prob = ShootingProblem(model, rec, weights, seg, stride)
        fit = prob.fit(values, names, states=states, max_nfev=max_nfev)
        values, states = fit.values, fit.states
        if progress:
            progress(f"nominal refit pass {k + 1}: {fmt_rms(prob.rms(fit.residual))}")
        worst = worst_undetermined(fit, model, rig_values) if len(held) < MAX_HELD else None
        if worst is not None:
            held[worst[0]] = worst[1]
            if progress:
                progress(f"  {worst[0]}: {worst[1]}")
            names = [n for n in names if n not in held]
            values = {**fit.values, **{n: rig_values[n] for n in names}, **{n: rig_values[n] for n in held}}
            states = None
            continue
        k += 1
        new = balanced_weights([_rms(fit.residual[:, 0]), _rms(fit.residual[:, 1])], noise_rms)
        change = np.max(np.abs(np.log(new / weights))[list(model.signals())])
        if change < math.log(1.5) or k >= max_passes:
            break
        weights = new
    fit.held = held
    # The weights the last pass used: its cost is then comparable with every later fit's.
    return fit, weights


def _rms(a):
    return float(np.sqrt(np.mean(np.square(a))))


def fmt_rms(rms):
    """``{"x": .., "theta": ..}`` as a short text."""
    from .numbers import rms_text
    return rms_text(rms) + " RMS"
