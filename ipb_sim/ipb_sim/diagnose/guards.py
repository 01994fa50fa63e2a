"""Guards against confident nonsense: a failed nominal refit, effects fitted to zero size.

* :func:`refit_failure`: the nominal model *could not be fitted* when, in a
  signal (fit part or held-out part), its refit leaves more than
  ``FAIL_FACTOR`` times the encoder quantisation RMS **and** more than
  ``FAIL_SHARE`` of the signal's own RMS variation about its mean (the
  refit does not describe the motion itself), or a refit parameter sits on
  one of its bounds.  No effect is then reported: every effect's evidence is
  measured against that refit, and against a broken refit anything helps.
  Both parts are needed: a strong effect on a large excitation leaves
  hundreds of times the noise (a 0.1 N Coulomb friction under a 0.25 N
  drive: 450x, 1 % of the motion) and is what the search is for, while the
  broken refit of issue 10's balancing run left 200 000x / 3 400x the noise,
  more than the motion itself.
* :func:`params_at_lower_bound`: a candidate whose fitted size sits on its
  lower bound (zero friction, zero delay) is not a finding, whatever else
  improved the fit; nor is one on a finite upper bound, the edge of the
  effect's physical range (a belt damped beyond critical, which no longer
  rings and only mimics a delay's lag).
"""
import math

import numpy as np

FAIL_FACTOR = 100.0
FAIL_SHARE = 0.3
#: A parameter is on a bound when within this share of its fit scale of it.
BOUND_TOLERANCE = 1e-3
SIGNALS = ("x", "theta")


def on_bound(value, spec):
    """``"lower"``, ``"upper"`` or ``None``: whether ``value`` sits on a bound of ``spec`` (a FreeParam)."""
    tol = BOUND_TOLERANCE * abs(spec.scale)
    low = math.isfinite(spec.lower) and value - spec.lower <= tol
    high = math.isfinite(spec.upper) and spec.upper - value <= tol
    return "lower" if low else ("upper" if high else None)


def refit_failure(score, noise, cut, q_all):
    """Why the nominal refit ``score`` failed (text naming parameter or signal), or ``None``.

    Parameters
    ----------
    score : Score
        The nominal refit (train residual of the fit part, held-out residual of the whole recording).
    noise : array (2,)
        Encoder quantisation RMS [m, rad].
    cut : int
        First held-out sample.
    q_all : array (n, 2)
        The measured positions of the whole recording.
    """
    model = score.model
    reasons = []
    for name in score.stderr:
        spec = model.free[name]
        side = on_bound(score.values[name], spec)
        if side:
            reasons.append(f"{name} sits on its {side} bound ({score.values[name]:.4g} {spec.unit})")
    for s in model.signals():
        for part, r, q in (("fit part", score.train_residual[:, s], q_all[:cut, s]),
                           ("held-out part", score.holdout_residual[cut:, s], q_all[cut:, s])):
            rms = math.sqrt(float((r ** 2).mean()))
            spread = float(np.std(q))
            if not (rms <= FAIL_FACTOR * noise[s] or rms <= FAIL_SHARE * spread):
                unit, k = ("mm", 1e3) if s == 0 else ("mrad", 1e3)
                reasons.append(f"the {SIGNALS[s]} residual on the {part} is {rms * k:.3g} {unit} RMS, "
                               f"{rms / noise[s]:.0f}x the encoder noise and {100 * rms / max(spread, 1e-300):.0f} % "
                               f"of the signal's own variation (limits {FAIL_FACTOR:.0f}x and "
                               f"{100 * FAIL_SHARE:.0f} %)")
    return "; ".join(reasons) if reasons else None


def params_at_lower_bound(score, effects):
    """Names ``effect.param`` of the fitted (non-fixed) sizes of ``effects`` on their lower bound."""
    return params_on_bound(score, effects, "lower")


def params_on_bound(score, effects, side):
    """Names ``effect.param`` of the fitted (non-fixed) sizes of ``effects`` on their ``side`` bound."""
    model = getattr(score, "model", None)
    if model is None:
        return []
    out = []
    for e in effects:
        for key in model.terms[model.term_index(e)].param_names:
            full = f"{e}.{key}"
            if full in score.stderr and full in model.free and \
                    on_bound(score.values[full], model.free[full]) == side:
                out.append(full)
    return out


def failed_verdict(reason):
    """Verdict text of a nominal refit that could not be fitted."""
    return (f"the nominal model could not be fitted to this recording: {reason}; no effect is reported "
            f"on top of a failed refit (check the rig file, the signal units and signs, and that the "
            f"recording is of this rig)")
