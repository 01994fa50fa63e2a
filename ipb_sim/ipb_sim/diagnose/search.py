"""The search for missing physics: which effects, alone, greedily together, or in pairs.

Every applicable effect is fitted alone against the nominal refit; the best
finding is kept and the others are added greedily on top of it.  When no
effect alone is a finding, pairs of the likeliest effects are fitted together
(:func:`try_pairs`): one effect can hide another's signature until both are
modelled.  Results travel as :class:`Candidate` objects; turning them into the
JSON contract is :mod:`.result`'s job.  Every trial runs through
:func:`.trials.attempt`: one whose fit fails is reported and skipped.
"""
import time
from dataclasses import dataclass, field

import numpy as np

from . import catalogue, guards, verdict
from . import stepwise, ties as ties_rule
from .numbers import heldout_change, heldout_evidence, num
from .trials import attempt, finite

#: Effects that need a minimum excitation beyond :func:`.catalogue.not_applicable`: a quadratic
#: pivot drag differs from viscous friction only at pivot rates of order 1 rad/s (free swings run
#: at 2-4 rad/s RMS); a balancing run stays near 0.13 rad/s RMS (closed-loop suite), where a
#: drag that matters in a swing is 100x below the pivot's other torques and the fit uses it to
#: absorb something else.
MIN_PIVOT_RATE_RMS = {"pendulum_air_drag": 0.5}

#: Most LM steps of the final refit of the model with every finding (:func:`_converged`).
FINAL_MAX_ITER = 100

#: When no effect alone is a finding, pairs among this many effects are tried (those that
#: alone lowered the fit-part error most): at most 6 pair fits.
PAIR_POOL = 4


@dataclass(eq=False)  # compared by identity: a Score holds arrays
class Candidate:
    """One effect tried on top of a reference fit.

    Attributes
    ----------
    name : str
        The effect (catalogue name).
    score : Score
        The fitted model that contains it (and the reference's effects).
    evidence : dict
        Evidence against the reference (:meth:`.candidates.Engine.evidence`),
        plus ``at_lower_bound`` (1.0 when a fitted size sits on its lower
        bound: not a finding whatever the gain, :mod:`.guards`).
    """

    name: str
    score: object
    evidence: dict

    @property
    def is_finding(self):
        """Whether the evidence meets every finding criterion (:func:`.verdict.is_finding`)."""
        return verdict.is_finding(self.evidence)


@dataclass
class SearchResult:
    """What :func:`search` found."""

    findings: list = field(default_factory=list)   # Candidate, in the order accepted
    ties: list = field(default_factory=list)       # [name, name] judged indistinguishable
    scored: list = field(default_factory=list)     # every single-effect Candidate
    skipped: dict = field(default_factory=dict)    # effect -> why it was not tried
    pairs: list = field(default_factory=list)      # every pair trial (dicts, see try_pairs)
    head_to_head: list = field(default_factory=list)  # tie-rule trials (dicts, see .ties)
    backward: list = field(default_factory=list)   # backward-step trials (dicts, see .stepwise)
    final: object = None                           # Score with every finding (None: the last's)
    failed: list = field(default_factory=list)     # trials whose fit failed ({"trial", "reason"}, .trials)
    stretch: object = None                         # .stretch.Prescreen of a long recording (None: searched whole)
    on_top: list = field(default_factory=list)     # greedy rounds' trials ({"effect", "on", heldout_improvement, delta_bic})

    def best(self, nominal):
        """Score of the model with every finding (``nominal`` when none)."""
        if not self.findings:
            return nominal
        return self.final if self.final is not None else self.findings[-1].score


def candidate(engine, name, score, ref):
    """A :class:`Candidate` of ``name`` fitted as ``score`` against ``ref``, with the bound guard."""
    ev = dict(engine.evidence(score, ref))
    at = guards.params_at_lower_bound(score, [name])
    ev["at_lower_bound"] = float(bool(at))
    ev["_at_lower_bound"] = at
    up = guards.params_on_bound(score, [name], "upper")
    ev["at_upper_bound"] = float(bool(up))
    ev["_at_upper_bound"] = up
    spec = engine.specs.get(name)
    why = None
    if spec is not None and spec.implausible is not None:
        term = score.model.terms[score.model.term_index(name)]
        why = spec.implausible({k: score.values[f"{name}.{k}"] for k in term.param_names}, score.model)
    ev["implausible"] = float(why is not None)
    ev["_implausible"] = why
    return Candidate(name, score, ev)


def search(engine, nominal, specs, say, max_findings=3, out=None, screen=False):
    """Run the whole search (module docstring) and return a :class:`SearchResult`.

    ``out``: the :class:`SearchResult` to fill in (its caller keeps what was found when interrupted).
    ``screen``: only tell which effects have support (a long recording's stretch): the findings are
    neither polished nor revisited (no re-contest, backward step or final refit).
    """
    out = SearchResult() if out is None else out
    applicable, skipped = applicability(engine, nominal.model, specs)
    out.skipped.update(skipped)
    for k, name in enumerate(applicable, 1):
        t0 = time.monotonic()
        c = attempt(f"{name} alone", lambda: candidate(
            engine, name, finite(engine.fit((name,), nominal, grid_effect=name)), nominal), out.failed)
        if c is None:
            out.skipped[name] = f"its fit failed: {out.failed[-1]['reason']}"
            continue
        out.scored.append(c)
        ev = c.evidence
        notes = "".join(f" ({text})" for flag, text in (
            ("at_lower_bound", "size at its lower bound"), ("at_upper_bound", "at the upper bound of its range"),
            ("implausible", f"outside its physical range: {ev['_implausible']}")) if ev[flag])
        say(f"[{k}/{len(applicable)}] {name}: {heldout_evidence(ev)}{notes} ({time.monotonic() - t0:.1f} s)")
    for name, why in out.skipped.items():
        say(f"skipped {name}: {why}")
    ranked = verdict.rank(out.scored)
    if not ranked:
        if len(out.scored) >= 2:
            # No effect alone is a finding: two effects may only show together (e.g. one
            # hides the other's signature), so pairs are tried before giving up.
            out.findings, out.pairs = try_pairs(engine, nominal, out.scored, say, out.failed)
            if out.findings and not screen:
                out.final = _converged(engine, out.findings[-1].score, failed=out.failed)
        return out
    # The tie rule (.ties): correlated runners-up are fitted on top of the best and back.
    def correlation(a, b):
        return signature_correlation(nominal, a, b, engine.weights)

    best, dropped, tied, out.head_to_head = attempt(
        "the tie rule", lambda: ties_rule.resolve(engine, nominal, ranked, correlation, say), out.failed,
        say) or (ranked[0], [], [], [])
    best = best if screen else _polished(engine, best, nominal, out.failed)
    out.findings.append(best)
    out.ties = [[best.name, r.name] for r in tied]
    # Step 2 tries the other effects with any support on the fit part on top of the first finding
    # (one effect can hide another until it is modelled); later rounds keep those that helped in
    # the round before (greedy forward selection on the findings so far).
    rest = [r for r in out.scored if r.name != best.name and r not in tied and r.name not in dropped
            and r.evidence["fit_improvement"] >= verdict.MIN_FIT_FOR_SECOND_ROUND]
    base = best.score
    while rest and len(out.findings) < max_findings:
        trials = []
        for r in rest:
            c = attempt(f"{r.name} on top of {', '.join(base.effects)}", lambda: candidate(
                engine, r.name, finite(engine.fit(base.effects + (r.name,), base, grid_effect=r.name)), base),
                out.failed, say)
            if c is None:
                continue
            trials.append(c)
            out.on_top.append({"effect": r.name, "on": list(base.effects),
                               "heldout_improvement": float(c.evidence["heldout_improvement"]),
                               "delta_bic": float(c.evidence["delta_bic"])})
            say(f"  + {r.name} on top of {', '.join(base.effects)}: {heldout_change(c.evidence['heldout_improvement'])}")
        good = verdict.rank(trials)
        if not good:
            break
        out.findings.append(good[0] if screen else _polished(engine, good[0], base, out.failed))
        base = out.findings[-1].score
        rest = [r for r in rest if r.name != good[0].name and any(g.name == r.name for g in good[1:])]
    if screen:
        return out
    # Step 3 (.stepwise): decisions made before the later findings were modelled are revisited.
    beaten = [c for c in out.scored if c.name in dropped]
    out.findings, base, more_ties, records = attempt(
        "the re-contest of the first finding", lambda: stepwise.recontest(
            engine, out.findings, base, beaten, correlation, candidate, say), out.failed, say) \
        or (out.findings, base, [], [])
    out.ties += more_ties
    out.head_to_head += records
    out.findings, out.final, out.backward = attempt(
        "the backward step", lambda: stepwise.backward(engine, out.findings, base, candidate, say), out.failed,
        say) or (out.findings, base, [])
    out.final = _converged(engine, out.final, failed=out.failed)
    return out


def _converged(engine, score, max_iter=FINAL_MAX_ITER, failed=None):
    """``score`` refitted from itself until the fit converges (at most ``max_iter`` steps) when
    that lowers its cost (and does not fail: ``failed`` gets the record), else ``score``: the
    reported model.

    The decisions above compare fits of a fixed number of steps; the parameters a finding
    reports are the converged ones (a stiff belt stood at 15.5e3 N/m and 14 N s/m after 30
    steps and at 20.1e3 and 20.2 after 100; truth 20e3 and 20).
    """
    again = attempt(f"the refit of {', '.join(score.effects)} to convergence",  # stops early when converged
                    lambda: finite(engine.fit(score.effects, score, max_iter=max_iter)),
                    [] if failed is None else failed)
    return again if again is not None and again.train_cost < score.train_cost else score


def _polished(engine, c, ref, failed=None):
    """``c`` refitted from its own fit (no grid) when that lowers its cost: the base of what follows.

    A candidate fit stops after a fixed number of steps; when the accepted one had not
    converged, every effect tried on top of it "improved" the held-out error by ~100 % (a
    belt on a balancing run) by finishing that fit, not by its physics.
    """
    again = _converged(engine, c.score, max_iter=30, failed=failed)
    if again is c.score:
        return c
    return attempt(f"{c.name} refitted", lambda: candidate(engine, c.name, again, ref),
                   [] if failed is None else failed) or c


def applicability(engine, model, specs):
    """``(names, skipped)``: the effects of ``specs`` that ``engine``'s fit part can reveal, and why not the others."""
    names, skipped = [], {}
    for name, spec in specs.items():
        why = catalogue.not_applicable(spec, model, engine.train) or _not_excited(name, engine.train)
        if why:
            skipped[name] = why
        else:
            names.append(name)
    return names, skipped


def _not_excited(name, rec):
    """Why ``rec`` cannot reveal effect ``name`` (:data:`MIN_PIVOT_RATE_RMS`), or ``None``."""
    need = MIN_PIVOT_RATE_RMS.get(name)
    if need is None:
        return None
    rate = float(np.sqrt(np.mean(np.gradient(rec.q[:, 1], rec.dt) ** 2)))
    if rate >= need:
        return None
    return (f"the pivot rate is {rate:.2g} rad/s RMS (a balancing run?); a quadratic drag needs "
            f">= {need:g} rad/s RMS to differ from viscous friction: record large swings")


def try_pairs(engine, nominal, scored, say, failed=None):
    """Fit pairs of effects when none alone is a finding.

    Pairs are formed from the ``PAIR_POOL`` candidates whose single fits
    lowered the fit-part error most; a pair is tried when at least one of its
    members lowered it by :data:`.verdict.MIN_FIT_FOR_SECOND_ROUND` alone (the
    support the greedy second round asks for).  Its partner need not: the real
    MultiArm swing's pair is quadratic drag with pivot dry friction, which alone
    fits to 0.  Two fits that went nowhere alone (on a null recording nearly
    every one) made pairs that cost a third of the diagnosis and were never a
    finding.  A pair is accepted when, against the
    nominal refit, it meets every finding criterion (:func:`verdict.is_finding`)
    *and* each of its effects meets them on top of the other one alone (so
    neither rides on its partner).  The pair with the larger held-out gain
    wins.

    Returns
    -------
    findings : list of Candidate
        The accepted pair's two effects (stronger first; each with its
        evidence on top of the other, both with the pair's fitted model as
        ``score``), or ``[]``.
    trials : list of dict
        Every pair tried: effects, whether accepted, held-out gain and ΔBIC
        against the nominal refit, and each member's held-out gain on top of
        the other.
    """
    def supported(c):  # NaN is no support
        return c.evidence["fit_improvement"] >= verdict.MIN_FIT_FOR_SECOND_ROUND

    pool = sorted(scored, key=lambda c: -c.evidence["fit_improvement"])[:PAIR_POOL]
    if len(pool) >= 2 and not any(supported(c) for c in pool):
        say(f"  no pairs: no effect alone lowered the fit-part error by "
            f"{100 * verdict.MIN_FIT_FOR_SECOND_ROUND:.1f} % or more")
    alone = {c.name: c.score for c in pool}
    trials, best = [], None
    failed = [] if failed is None else failed

    def fit_pair(a, b):
        pair = finite(engine.fit((a.name, b.name), a.score, grid_effect=b.name, warm=_warm_start(engine, b)))
        return pair, candidate(engine, b.name, pair, nominal), {
            a.name: candidate(engine, a.name, pair, alone[b.name]),
            b.name: candidate(engine, b.name, pair, alone[a.name])}

    for i, a in enumerate(pool):
        for b in pool[i + 1:]:
            if not (supported(a) or supported(b)):
                continue
            fitted = attempt(f"pair {a.name} + {b.name}", lambda: fit_pair(a, b), failed, say)
            if fitted is None:
                continue
            pair, both, members = fitted
            ok = both.is_finding and all(m.is_finding for m in members.values()) \
                and not guards.params_at_lower_bound(pair, [a.name, b.name])
            ev = both.evidence
            trials.append({"effects": [a.name, b.name], "finding": bool(ok),
                           "heldout_improvement": float(ev["heldout_improvement"]),
                           "delta_bic": float(ev["delta_bic"]),
                           "member_heldout_improvement": {k: float(m.evidence["heldout_improvement"])
                                                          for k, m in members.items()}})
            say(f"  pair {a.name} + {b.name}: {heldout_change(ev['heldout_improvement'])}, "
                f"dBIC {num(ev['delta_bic'], '.0f')}{' (finding)' if ok else ''}")
            if ok and (best is None or ev["heldout_improvement"] > best[1]["heldout_improvement"]):
                order = sorted(members, key=lambda k: -members[k].evidence["heldout_improvement"])
                best = ([members[k] for k in order], ev)
    return (best[0] if best else []), trials


def _warm_start(engine, c):
    """``c``'s own fit as the start of a fit with ``c`` in it, or ``None`` (its grid).

    Its grid chose among its starts already, so one start from its fitted size replaces
    them.  Not when that fit left it at its lower bound (it has nothing to start from:
    the MultiArm swing's pivot friction fits to 0 alone and is half of its pair), nor
    for events or counts, which the grid finds in the partner's residual.
    """
    spec = engine.specs.get(c.name)
    if (spec is not None and (spec.fixed or spec.sparse)) or c.evidence.get("at_lower_bound"):
        return None
    return c.score


def signature_correlation(ref, a, b, weights):
    """Correlation of the changes two candidates make to the reference prediction (fit part).

    Near 1: they explain the same part of the residual (alternatives); near 0:
    different parts (both may be present).
    """
    sig = ref.model.signals()
    da = np.concatenate([(ref.train_residual[:, s] - a.train_residual[:, s]) * weights[s] for s in sig])
    db = np.concatenate([(ref.train_residual[:, s] - b.train_residual[:, s]) * weights[s] for s in sig])
    if np.std(da) == 0 or np.std(db) == 0:
        return 0.0
    return float(np.corrcoef(da, db)[0, 1])
