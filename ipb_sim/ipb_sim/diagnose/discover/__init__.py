"""Term discovery: when the catalogue has no answer, find the missing term from the residual (issue 14).

1. :mod:`.force_estimate` — the generalised force the fitted model misses
   (cart force, pivot torque) over time, with its 1-sigma, by inverse
   dynamics on filtered states;
2. :mod:`.sparse_fit` — sparse regression of it on :mod:`.library` (PySINDy's
   STLSQ) after projecting out the nominal model's own features;
3. :mod:`.trial` — each proposed term is fitted into the model as a ``term``
   effect with the nominal parameters and scored on held-out data with the
   catalogue's criteria; :mod:`.constancy` then requires that the held-out part alone gives
   it the same coefficient (a stand-in for another function does not: a detent fitted as a
   cubic spring); :mod:`.words` says what an accepted one is.

:func:`run` is the one call the diagnosis pipeline makes.  It runs when
asked (``ipb diagnose --discover``) or, by default, when the model with the
catalogue findings still leaves more than ``verdict.NOISE_FACTOR`` times the
encoder noise (:func:`significant_residual`).
"""
import dataclasses
from dataclasses import dataclass, field

import numpy as np

from .. import verdict
from ..errors import DiagnoseError
from ..numbers import heldout_evidence
from . import constancy, force_estimate, score_test, sparse_fit, words
from .trial import fit_term, rig_effect

#: At most this many candidate terms are fitted alone, and at most ``MAX_TERMS`` accepted (the best
#: held-out finding first, then the others again on top of it, as the catalogue search does).
MAX_TRIALS = 3
MAX_TERMS = 2
#: Candidates fitted on top of the accepted terms per stepwise round (:func:`run`, stage 3).
STEP_TRIALS = 2
#: Near-collinear alternatives of a proposal tried with it (the best held-out one is kept).
MAX_ALTERNATIVES = 1
#: Accepted terms that leave the model above ``verdict.NOISE_FACTOR`` x the encoder noise must at
#: least cut the excess RMS over the noise to this share of where it started, else they are a
#: partial explanation (not proposed).  On the discovery suite the right library terms left <= 0.02
#: of it (a stiffening pivot spring: 2.4x of 136x, its large swings fit to a little above the
#: noise), the library's stand-ins for outside physics >= 0.35 (x*u for a cos(theta)*u gain: 6.8x of
#: 17.5x; theta**3 for an x*theta torque: 13.5x of 18.8x); chosen on that suite, so its numbers
#: are in-sample for this rule.
MAX_LEFT_SHARE = 0.1


@dataclass
class Discovery:
    """What :func:`run` found (``discovered`` is the JSON list; ``score`` the final model)."""

    ran: bool
    reason: str
    score: object
    discovered: list = field(default_factory=list)
    tried: list = field(default_factory=list)
    selections: dict = field(default_factory=dict)
    estimate: object = None
    text: str = ""
    base: object = None  # the Score the search started from (catalogue findings only)
    partial: list = field(default_factory=list)  # findings that left > NOISE_FACTOR x the noise

    def to_json(self):
        """The ``fit.discovery`` block of the diagnosis JSON."""
        sel = {}
        for on, s in self.selections.items():
            sel[on] = {"support": s.support, "coefficients": s.coef, "stderr": s.stderr,
                       "explained": s.explained, "bic_gain": s.bic_gain, "contributions": s.contributions,
                       "columns": [c.name for c in s.columns], "dropped": s.dropped,
                       "effective_samples": s.n_eff}
        est = None
        if self.estimate is not None:
            e = self.estimate
            est = {on: {"rms": float(np.sqrt(np.mean(e.signal(on)[0][e.valid] ** 2))),
                        "sigma_rms": float(np.sqrt(np.mean(e.signal(on)[1][e.valid] ** 2))),
                        "unit": "N" if on == "cart" else "N m"} for on in e.coordinates()}
            est["window_s"] = float(e.window * (e.t[1] - e.t[0]))
        return {"ran": self.ran, "reason": self.reason, "verdict": self.text, "selections": sel,
                "tried": self.tried, "partial": list(self.partial), "force_estimate": est}


def residual_over_noise(score, noise_rms, cut=None):
    """Largest RMS over the encoder noise of ``score``'s fit-part residual and (with ``cut``) held-out one."""
    sig = score.model.signals()
    parts = [score.train_residual] + ([score.holdout_residual[cut:]] if cut is not None else [])
    return max(float(np.sqrt(np.mean(p[:, s] ** 2))) / noise_rms[s] for p in parts for s in sig)


def significant_residual(score, noise_rms, cut=None):
    """True when ``score`` leaves more than ``verdict.NOISE_FACTOR`` x the noise (any signal).

    On the fit part and, with ``cut`` (the first held-out sample), on the held-out part too: the
    same two residuals the verdict reads before it says the model explains the recording to the
    noise level (:func:`ipb_sim.diagnose.result.build_result`).
    """
    return residual_over_noise(score, noise_rms, cut) > verdict.NOISE_FACTOR


def passive(lib_term, coefficient):
    """False for a dissipative library term fitted with the sign that would put energy in."""
    return not lib_term.dissipative or coefficient * lib_term.sign > 0


def run(engine, base, rec, noise_rms, mode=None, progress=None):
    """Discover missing terms on top of Score ``base``; returns a :class:`Discovery`.

    ``mode``: True (always), False (never), None (when :func:`significant_residual`).
    """
    say = progress or (lambda msg: None)
    if mode is False:
        return Discovery(False, "not requested", base)
    if mode is None and not significant_residual(base, noise_rms, engine.cut):
        return Discovery(False, "the model explains the recording to the noise level", base)
    try:
        est = force_estimate.estimate(base, rec, noise_rms)
    except DiagnoseError as exc:
        return Discovery(False, str(exc), base)
    rows = np.arange(engine.cut)
    selections = {on: sparse_fit.fit(est, on, rows) for on in est.coordinates()}
    groups = []  # each: [(LibraryTerm, start)] of near-collinear forms, best tested first
    for on, sel in selections.items():
        say(f"discover: {on} residual force: STLSQ picks {', '.join(sel.support) or 'nothing'} "
            f"(explains {100 * sel.explained:.0f} % of its variance, BIC gain {sel.bic_gain:.0f})")
        for lib_term, coef, _ in sel.proposals():
            alts = sel.alternatives(lib_term.expression)[:MAX_ALTERNATIVES]
            groups.append((sel.contributions.get(lib_term.expression, 0.0), [(lib_term, coef)] + alts))
    groups.sort(key=lambda g: -g[0])
    hints = [c.words for on, sel in selections.items() for c in sel.columns
             if c.term is None and c.name in sel.coef]
    # Candidates: every proposal and its near-collinear alternatives, strongest group first.
    cands, seen = [], set()
    for _, group in groups:
        for lib_term, coef in group:
            if lib_term.key not in seen:
                seen.add(lib_term.key)
                cands.append((lib_term, coef))
    # The score test in the shooting problem adds the terms it predicts to pass the dBIC criterion
    # (the cart's force estimate misses small terms); all are tried in the order of its predicted gain.
    try:
        ranked = score_test.rank(engine, base, est)
    except (DiagnoseError, np.linalg.LinAlgError, ValueError) as exc:
        say(f"discover: score test not available ({exc})")
        ranked = []
    share = {r.term.key: r.share for r in ranked}
    for r in score_test.candidates(ranked):
        if r.term.key not in seen:
            seen.add(r.term.key)
            cands.append((r.term, r.coefficient))
    if ranked:
        say("discover: score test (predicted dBIC): " + ", ".join(
            f"{r.term.expression} on the {r.term.on} {r.delta_bic:.0f}" for r in ranked[:4]))
    cands.sort(key=lambda c: -share.get(c[0].key, 0.0))
    ranked_all, cands = cands, cands[:MAX_TRIALS]
    tried = []

    def trial(ref, lib_term, coef, stage):
        label, cand = fit_term(engine, ref, lib_term, coef)
        ev = engine.evidence(cand, ref)
        value = float(cand.values[f"{label}.coefficient"])
        energy_in = not passive(lib_term, value)
        ok = verdict.is_finding(ev) and not energy_in
        se = float(ev["_stderr"].get("coefficient", float("nan")))
        const = None
        if ok:  # the held-out part alone must give the term the same coefficient (.constancy)
            try:
                const = constancy.check(engine, cand, f"{label}.coefficient")
            except (DiagnoseError, np.linalg.LinAlgError, ValueError) as exc:
                say(f"discover: held-out coefficient of {lib_term.expression} not available ({exc})")
            ok = const is None or const.constant
        tried.append({"on": lib_term.on, "expression": lib_term.expression, "family": lib_term.family,
                      "stage": stage, "start": float(coef), "coefficient": value, "stderr": se,
                      "finding": bool(ok), "energy_input": energy_in,
                      "constancy": None if const is None else const.to_json(),
                      "evidence": {k: float(v) for k, v in ev.items() if not k.startswith("_")}})
        drift = "" if const is None or const.constant else (
            f" (not a constant coefficient: the held-out part alone gives {const.heldout:.4g}, "
            f"{100 * const.drift:+.0f} %, z {const.z:.1f}: it stands in for another function)")
        say(f"discover: term {value:.4g} * {lib_term.expression} on the {lib_term.on} ({stage}): "
            f"{heldout_evidence(ev)}{' (finding)' if ok else ''}"
            f"{' (a friction that would put energy in: not that friction)' if energy_in else ''}{drift}")
        return (lib_term, label, cand, ev, value, se) if ok else None

    # Stage 1: each candidate alone on the reference model; the best held-out finding is kept.
    # A finding that leaves the model at the noise level ends the search (the candidates after it
    # rank lower in the score test and can only tie with it; each trial is a whole shooting fit).
    alone = []
    for t, c in cands:
        r = trial(base, t, c, "alone")
        if r is not None:
            alone.append(r)
            if not significant_residual(r[2], noise_rms, engine.cut):
                break
    alone.sort(key=lambda r: -r[3]["heldout_improvement"])
    cur, found, accepted = base, [], set()

    def accept(r):
        lib_term, label, cand, ev, value, se = r
        accepted.add(lib_term.key)
        found.append({"on": lib_term.on, "expression": lib_term.expression, "family": lib_term.family,
                      "label": label, "coefficient": value, "stderr": se, "unit": lib_term.unit,
                      "evidence": {k_: float(v) for k_, v in ev.items() if not k_.startswith("_")},
                      "rig_effect": rig_effect(cand, label),
                      "summary": words.describe(lib_term, value, se, ev["heldout_improvement"])})
        return cand

    for k, r in enumerate(alone):
        if len(found) >= MAX_TERMS or (found and not significant_residual(cur, noise_rms, engine.cut)):
            break
        if k > 0:  # Stage 2: the other findings must pass again on top of those accepted so far.
            r = trial(cur, r[0], r[4], "on top")
            if r is None:
                continue
        cur = accept(r)
    # Stage 3 (stepwise): a term can show only once another is modelled (its signature hidden
    # under the first's), so while the accepted terms leave a significant residual, the next
    # candidates (STLSQ on the new residual's force, then the ranking's untried ones) are fitted
    # on top and the best held-out finding is added.
    on_top_tried = {t["expression"] + "@" + t["on"] for t in tried if t["stage"] != "alone"}
    while found and len(found) < MAX_TERMS and significant_residual(cur, noise_rms, engine.cut):
        nxt = [(t, c) for t, c in next_candidates(cur, rec, noise_rms, rows, say) + ranked_all
               if t.key not in accepted and f"{t.expression}@{t.on}" not in on_top_tried][:STEP_TRIALS]
        passed = []
        for t, c in nxt:
            on_top_tried.add(f"{t.expression}@{t.on}")
            r = trial(cur, t, c, "stepwise")
            if r is not None:
                passed.append(r)
        if not passed:
            break
        cur = accept(max(passed, key=lambda r: r[3]["heldout_improvement"]))
    partial, left = [], residual_over_noise(cur, noise_rms, engine.cut)
    start = residual_over_noise(base, noise_rms, engine.cut)
    if found and left > verdict.NOISE_FACTOR and left - 1.0 > MAX_LEFT_SHARE * (start - 1.0):
        # The terms help but the model with them still leaves more than the noise level the
        # search triggers at, and more than MAX_LEFT_SHARE of the excess it started from: they
        # stand in for physics the library does not have (a hint, not a discovery; the
        # improved model stays without them).
        say(f"discover: with {', '.join(f['expression'] for f in found)} the model still leaves {left:.1f}x "
            f"the encoder noise: a partial explanation, not proposed")
        partial, found, cur = found, [], base
    if found:
        text = " ".join(f["summary"] for f in found)
    elif partial:
        text = words.partial(partial, left)
    else:
        unstable = [(t["expression"], t["constancy"]["fit"], t["constancy"]["heldout"]) for t in tried
                    if t["constancy"] and not t["constancy"]["constant"]]
        text = words.nothing_passed([t["expression"] for t in tried], hints, unstable)
    return Discovery(True, "requested" if mode else "the catalogue left a significant residual", cur,
                     found, tried, selections, est, text, base, partial)


def next_candidates(score, rec, noise_rms, rows, say):
    """``[(LibraryTerm, start)]``: STLSQ's proposals for the force ``score`` still misses (fit rows)."""
    try:
        est = force_estimate.estimate(score, rec, noise_rms)
    except DiagnoseError as exc:
        say(f"discover: no force estimate on top of the accepted terms ({exc})")
        return []
    out = []
    for on in est.coordinates():
        sel = sparse_fit.fit(est, on, rows)
        out += [(lib_term, coef) for lib_term, coef, _ in sel.proposals()]
    return out


def improved_rig(score, specs):
    """The improved rig of ``score``: catalogue effects as usual, discovered terms as ``term`` effects."""
    from ..result import model_rig
    labels = [e for e in score.effects if e.startswith("term_")]
    catalogue_only = dataclasses.replace(score, effects=tuple(e for e in score.effects if e not in labels))
    rig = model_rig(catalogue_only, specs)
    return rig.with_overrides({"effects": list(rig.effects) + [rig_effect(score, lab) for lab in labels]})


def attach(result, disc):
    """Put ``disc`` into the diagnosis JSON: ``discovered`` and ``fit.discovery``; extend the verdict."""
    result["discovered"] = list(disc.discovered)
    result["fit"]["discovery"] = disc.to_json()
    if not disc.ran:
        return
    fit = result["fit"]
    if disc.discovered:
        head = fit["verdict"] if result["findings"] else ""
        fit["verdict"] = (head + "; " if head else "") + "outside the catalogue: " + disc.text
    elif not result["findings"]:
        fit["verdict"] = f"{fit['verdict']}; term search: {disc.text}"
