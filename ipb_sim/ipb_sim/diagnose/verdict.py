"""Verdicts: which candidates count as missing physics, their order, and ties.

A candidate is a *finding* only if all hold (against the reference model):

* the held-out weighted squared error falls by at least ``MIN_HELDOUT`` (2 %),
* that fall is significant: consistent across ~1 s held-out blocks (paired
  t >= ``MIN_T``) or a held-out likelihood ratio >= ``MIN_LR`` (effective
  samples; about p < 1e-5 for one parameter),
* the information criterion on the fit part prefers it (``delta_bic >= MIN_BIC``,
  with the effective sample count; this is the likelihood-ratio test that its
  parameters differ from zero),
* none of its fitted sizes sits on its lower bound (``at_lower_bound``, set by
  :func:`ipb_sim.diagnose.search.candidate`): an effect fitted to zero size
  cannot be what improved the fit, whatever did; nor on a finite upper bound
  (``at_upper_bound``): the edge of the effect's physical range, where it
  mimics something else; nor outside the range its spec calls physical
  (``implausible``: a belt damped beyond critical lags like a delay).

The Jacobian standard errors are reported but do not decide: near-degenerate
directions among the refit nominal parameters and shooting states make the
Wald statistic ``value / stderr`` unreliable (a cart-only fit at the noise
level gave z = 0.6), while the likelihood ratio is not affected.

Findings are ranked by the held-out gain.  Two findings are
*indistinguishable* when they change the prediction alike (correlation of
their changes >= ``TIE_CORRELATION``), their held-out errors do not differ
significantly (paired block t below ``TIE_T``) and the weaker explains at
least ``TIE_SHARE`` of the stronger's gain; the report then names an experiment
that would separate them.  No finding means "the nominal model explains the
recording to the noise level" when the refit residual is within
``NOISE_FACTOR`` of the encoder noise, and "no catalogue effect explains the
remaining mismatch" otherwise.
"""
import math

import numpy as np

MIN_HELDOUT = 0.02
MIN_T = 2.5
MIN_LR = 20.0
MIN_BIC = 10.0
TIE_T = 2.0
TIE_SHARE = 0.7
TIE_CORRELATION = 0.7

#: Step 2 of the search (effects added on top of the first finding) tries the effects that alone
#: lowered the fit-part error by at least this fraction.  Small: an effect can hide another until
#: it is modelled (a 6 ms delay hid a 4 mrad track tilt, which alone lowered it by 0.45 %); it
#: leaves out the effects fitted to zero size and fits that went nowhere (a belt fitted to a run
#: with no belt: +510 % held-out error).
MIN_FIT_FOR_SECOND_ROUND = 0.001

NULL_VERDICT = "the nominal model explains the recording to the noise level"
#: The null verdict is only said when the refit residual is within this factor of the noise.
NOISE_FACTOR = 2.0


def unexplained(ratio, where="", pairs_tried=0):
    """Verdict when no effect is a finding but the residual is well above the noise."""
    tail = (f"neither one effect nor any of the {pairs_tried} pair(s) of the likeliest effects "
            f"explains it; the missing physics is outside the catalogue") if pairs_tried else \
        "the missing physics is outside the catalogue or needs more than one effect at once"
    return (f"no catalogue effect explains the remaining mismatch: the refit nominal model leaves "
            f"{ratio:.0f}x the encoder noise (RMS){where}; {tail}")

#: Experiments that separate pairs (unordered) of effects.
SEPARATING = {
    frozenset(("cart_coulomb_friction", "voltage_deadzone")):
        "reverse the voltage while the cart is still moving (or push the cart by hand with the motor "
        "leads open): Coulomb friction acts on the cart's velocity sign, a dead zone on the voltage's",
    frozenset(("pendulum_coulomb_friction", "pendulum_air_drag")):
        "release free swings from several amplitudes (e.g. 10, 30, 90 deg): Coulomb friction removes a "
        "fixed angle per swing, air drag a loss growing with amplitude",
    frozenset(("pendulum_coulomb_friction", "pendulum_encoder_slip")):
        "let the pendulum swing with the cart held still: slip needs cart reversals, friction does not",
    frozenset(("input_delay", "belt_compliance")):
        "apply sharp voltage steps and record at the highest rate: a delay shifts the response, an "
        "elastic belt rings at its resonance",
    frozenset(("input_delay", "voltage_deadzone")):
        "apply a slow voltage ramp through zero: a dead zone delays motion only at small voltages, a "
        "transport delay shifts every change equally",
    frozenset(("track_tilt", "cart_coulomb_friction")):
        "command the same voltage steps in both directions and compare: a tilt makes them asymmetric, "
        "Coulomb friction does not",
    frozenset(("track_tilt", "voltage_deadzone")):
        "hold zero volts with the motor leads open and watch for drift: only a tilt moves the cart",
}


def is_finding(ev):
    """True when evidence ``ev`` meets every criterion of the module docstring."""
    return (ev["heldout_improvement"] >= MIN_HELDOUT
            and (ev["heldout_t"] >= MIN_T or ev.get("heldout_lr", 0.0) >= MIN_LR)
            and ev["delta_bic"] >= MIN_BIC
            and not ev.get("at_lower_bound", 0.0)
            and not ev.get("at_upper_bound", 0.0)
            and not ev.get("implausible", 0.0))


def rank(scored):
    """The findings among ``scored`` (:class:`~ipb_sim.diagnose.search.Candidate`), best held-out gain first."""
    good = [c for c in scored if is_finding(c.evidence)]
    return sorted(good, key=lambda c: -c.evidence["heldout_improvement"])


def tie(best, other, correlation=1.0):
    """True when ``other`` explains the held-out data as well as ``best`` (module docstring).

    ``correlation`` is that of the two candidates' changes to the prediction
    (:func:`ipb_sim.diagnose.search.signature_correlation`); below
    ``TIE_CORRELATION`` they explain different parts of the residual and are
    not alternatives.
    """
    if correlation < TIE_CORRELATION:
        return False
    eb, eo = best.evidence, other.evidence
    if eo["heldout_improvement"] < TIE_SHARE * eb["heldout_improvement"]:
        return False
    d = other.score.holdout_blocks - best.score.holdout_blocks
    if np.std(d) == 0:
        return True
    t = float(np.mean(d) / (np.std(d, ddof=1) / math.sqrt(d.size)))
    return t < TIE_T


def separating_experiment(a, b, specs):
    """Words for an experiment telling effects ``a`` and ``b`` apart."""
    known = SEPARATING.get(frozenset((a, b)))
    if known:
        return known
    return (f"record a run that excites {specs[a].signature} without {specs[b].signature} "
            f"(and the reverse)")
