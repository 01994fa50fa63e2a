"""The tie rule: two findings that explain the same residual are fitted against each other.

Two candidates whose changes to the prediction correlate
(:func:`~ipb_sim.diagnose.pipeline.signature_correlation` >= ``TIE_CORRELATION``)
are alternatives, not two findings: a delay and a soft belt both slow the
cart's response to a voltage step.  Before either is reported, each is fitted
*on top of the other* (both in one model, started from the other's fit) and
scored against the other alone by the finding criteria
(:func:`~ipb_sim.diagnose.verdict.is_finding`):

=============================  ==========================================================
A on top of B / B on top of A  outcome
=============================  ==========================================================
finding / not                  A explains what B does and more: A is kept, B dropped
not / finding                  B kept, A dropped
finding / finding              both are present (the greedy search adds the second)
not / not                      neither adds to the other: indistinguishable when they
                               also predict the held-out part alike (:func:`verdict.tie`),
                               else the stronger is kept
=============================  ==========================================================
"""
from . import verdict
from .numbers import heldout_change

KEEP_FIRST, KEEP_SECOND, BOTH, TIE = "keep_first", "keep_second", "both", "indistinguishable"


def head_to_head(engine, first, second, correlation, say=None):
    """Fit ``first`` and ``second`` (:class:`~.search.Candidate`) on top of each other.

    Returns
    -------
    outcome : str
        One of ``KEEP_FIRST``, ``KEEP_SECOND``, ``BOTH``, ``TIE``.
    record : dict
        For the JSON: both names, the outcome, the signature correlation and each
        one's held-out gain and ΔBIC on top of the other.
    """
    a, b = first.name, second.name
    b_on_a = engine.fit(first.score.effects + (b,), first.score, grid_effect=b)
    ev_b = engine.evidence(b_on_a, first.score)
    a_on_b = engine.fit(second.score.effects + (a,), second.score, grid_effect=a)
    ev_a = engine.evidence(a_on_b, second.score)
    a_adds, b_adds = verdict.is_finding(ev_a), verdict.is_finding(ev_b)
    if a_adds and b_adds:
        outcome = BOTH
    elif a_adds:
        outcome = KEEP_FIRST
    elif b_adds:
        outcome = KEEP_SECOND
    else:
        outcome = TIE if verdict.tie(first, second, correlation) else KEEP_FIRST
    if say:
        say(f"  tie rule {a} vs {b}: {a} on top of {b} {heldout_change(ev_a['heldout_improvement'], '')}, "
            f"{b} on top of {a} {heldout_change(ev_b['heldout_improvement'], '')} -> {outcome}")
    record = {"effects": [a, b], "outcome": outcome, "signature_correlation": float(correlation),
              "on_top": {a: {"heldout_improvement": float(ev_a["heldout_improvement"]),
                             "delta_bic": float(ev_a["delta_bic"]), "finding": bool(a_adds)},
                         b: {"heldout_improvement": float(ev_b["heldout_improvement"]),
                             "delta_bic": float(ev_b["delta_bic"]), "finding": bool(b_adds)}}}
    return outcome, record


def resolve(engine, nominal, ranked, correlation, say=None):
    """Apply the tie rule between the best finding and every correlated runner-up.

    Parameters
    ----------
    ranked : list of :class:`~.search.Candidate`
        Findings against the nominal refit, best first.
    correlation : callable(Score, Score) -> float
        Signature correlation of two candidates against the nominal refit.

    Returns
    -------
    best : :class:`~.search.Candidate`
        The finding that survives.
    dropped : list of str
        Runners-up explained by ``best`` (not tried again on top of it).
    ties : list of :class:`~.search.Candidate`
        Runners-up indistinguishable from ``best``.
    records : list of dict
        One per head-to-head (see :func:`head_to_head`).
    """
    best, dropped, ties, records = ranked[0], [], [], []
    for other in ranked[1:]:
        corr = correlation(best.score, other.score)
        if corr < verdict.TIE_CORRELATION:
            continue
        outcome, record = head_to_head(engine, best, other, corr, say)
        records.append(record)
        if outcome == KEEP_SECOND:
            dropped.append(best.name)
            best = other
        elif outcome == KEEP_FIRST:
            dropped.append(other.name)
        elif outcome == TIE:
            ties.append(other)
    # A runner-up that lost to an earlier best may have been re-admitted by a swap: keep it out.
    dropped = [d for d in dropped if d != best.name]
    return best, dropped, ties, records
