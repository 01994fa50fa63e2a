"""After the greedy search: re-contest the first finding's alternatives, drop findings the rest explain.

Greedy forward selection (:func:`.search.search`) decides in order, and its first
decisions are made while the later findings are still unmodelled.  Two
mistakes follow, both seen in the closed-loop suite:

* **the wrong one of two alternatives wins.**  A heavily damped belt and an
  input delay both lag the cart's response; with a pivot Coulomb friction not
  yet modelled, the belt absorbed part of that friction's residual and won the
  tie rule by 0.4 % of held-out error over the true 4 ms delay.
  :func:`recontest` repeats the tie rule between the first finding and every
  alternative it beat, this time *on top of the other findings*;
* **a finding the later ones make redundant stays.**  A belt accepted beside a
  delay (each helped the other while a track tilt was missing) no longer adds
  anything once the tilt is modelled.  :func:`backward` fits the model without
  each finding and drops, weakest first, any finding that is no longer a
  finding (:func:`.verdict.is_finding`) on top of all the others — the backward
  step of stepwise regression.

Both only run with two or more findings; a single finding has already been
judged against the nominal refit, the only base there is.
"""
from . import ties as ties_rule
from .numbers import heldout_change


def recontest(engine, findings, final, alternatives, correlation, make, say):
    """Repeat the tie rule between ``findings[0]`` and its beaten ``alternatives`` on top of the rest.

    Parameters
    ----------
    engine : Engine
    findings : list of Candidate
        The accepted findings, in the order accepted.
    final : Score
        The model with every finding.
    alternatives : list of Candidate
        Single-effect candidates the tie rule dropped in favour of ``findings[0]``.
    correlation : callable(Score, Score) -> float
        Signature correlation of two candidates (:func:`.search.signature_correlation`).
    make : callable(engine, name, score, ref) -> Candidate
        Builds a candidate with its evidence (:func:`.search.candidate`).
    say : callable(str)

    Returns
    -------
    findings, final, ties, records
        The (possibly swapped) findings and final model, pairs judged
        indistinguishable, and one head-to-head record per contest (with
        ``"on_top_of"``: the other findings).
    """
    ties, records = [], []
    if len(findings) < 2:
        return findings, final, ties, records
    top = findings[0]
    others = tuple(e for e in final.effects if e != top.name)
    base = engine.refit_without(final, (top.name,)) if alternatives else None  # the others alone
    for alt in alternatives:
        branch = engine.fit(others + (alt.name,), base, grid_effect=alt.name)
        first = make(engine, top.name, final, base)
        second = make(engine, alt.name, branch, base)
        outcome, record = ties_rule.head_to_head(engine, first, second, correlation(first.score, second.score),
                                                 say)
        record["on_top_of"] = list(others)
        records.append(record)
        if outcome == ties_rule.KEEP_SECOND:
            say(f"  re-contest on top of {', '.join(others)}: {alt.name} replaces {top.name}")
            # The replacement keeps its evidence against the nominal refit (as a first finding
            # does); the model with every finding is the branch.
            findings = [type(top)(alt.name, branch, alt.evidence)] + list(findings[1:])
            return findings, branch, ties, records
        if outcome == ties_rule.TIE:
            ties.append([top.name, alt.name])
    return findings, final, ties, records


def backward(engine, findings, final, make, say):
    """Drop, weakest first, every finding that is not a finding on top of all the others.

    Returns
    -------
    findings, final, records
        The remaining findings, the model with them, and one record per
        finding tested in each pass (``effect``, ``heldout_improvement`` and
        ``delta_bic`` on top of the others, ``dropped``).
    """
    records = []
    while len(findings) >= 2:
        trials = []
        for c in findings:
            without = engine.refit_without(final, (c.name,))
            trials.append((c, without, make(engine, c.name, final, without)))
        weak = [t for t in trials if not t[2].is_finding]
        drop = min(weak, key=lambda t: t[2].evidence["heldout_improvement"]) if weak else None
        for c, without, on_top in trials:
            ev = on_top.evidence
            records.append({"effect": c.name, "on_top_of": list(without.effects),
                            "heldout_improvement": float(ev["heldout_improvement"]),
                            "delta_bic": float(ev["delta_bic"]), "dropped": drop is not None and c is drop[0]})
        if drop is None:
            break
        c, without, on_top = drop
        say(f"  - {c.name} on top of {', '.join(without.effects)}: "
            f"{heldout_change(on_top.evidence['heldout_improvement'])}, no longer a finding: dropped")
        findings = [f for f in findings if f is not c]
        final = without
    return findings, final, records
