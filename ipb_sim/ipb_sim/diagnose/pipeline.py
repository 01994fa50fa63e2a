"""The whole diagnosis: refit, locate, try every effect, decide, build the improved model.

Search: every applicable effect alone against the nominal refit; the best
finding is kept and the others are added greedily on top of it.  When no
effect alone is a finding, pairs of the likeliest effects are fitted together
(:func:`try_pairs`): one effect can hide another's signature until both are
modelled.

:func:`diagnose` returns a :class:`Diagnosis` whose :meth:`~Diagnosis.to_json`
is the JSON contract of ``ipb diagnose --json`` (issue 3)::

    {"findings": [{"effect", "parameters", "stderr", "evidence", "summary"}, ...],
     "indistinguishable": [[NAME, NAME], ...],
     "mismatch": {"windows": [{"start", "end", "signal", "rms"}], "regions": [...]},
     "fit": {"nominal": {...}, "improved": {...}, "holdout": {...}, ...}}
"""
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..terms import registered_names
from . import catalogue, discover as discovery, localise, verdict
from .candidates import Engine, autocorrelation_time
from .closed_loop import closed_loop_section
from .data import MIN_SAMPLES
from .errors import DiagnoseError
from .model import MODES
from .refit import quantisation_rms
from .shooting import check_recording_fits_rig

SIGNALS = ("x", "theta")


@dataclass
class Diagnosis:
    """Everything a diagnosis found (the JSON plus what the report plots)."""

    result: dict
    rec: object
    cut: int
    nominal: object
    improved: object
    improved_rig: object
    weights: np.ndarray
    signals: tuple
    lines: list = field(default_factory=list)
    #: :func:`~ipb_sim.diagnose.closed_loop.closed_loop_section` (None: not a closed-loop recording).
    closed_loop: dict = None
    discovery: object = None  # discover.Discovery (issue 14)

    def to_json(self):
        """The JSON-contract dict."""
        return self.result


def _rms_dict(residual, signals, idx=slice(None)):
    return {SIGNALS[s]: float(np.sqrt(np.mean(residual[idx, s] ** 2))) for s in signals}


def _specs_for(rig, only=None):
    specs = dict(catalogue.SPECS)
    for name in registered_names():
        if name in specs or name in ("cart_viscous_friction", "pendulum_viscous_friction", "dc_motor",
                                     "force_actuator"):
            continue
        spec = catalogue.user_spec(name)
        if spec is not None:
            specs[name] = spec
    present = {e["name"] for e in rig.effects}
    specs = {k: v for k, v in specs.items() if k not in present}
    if only is not None:
        unknown = [e for e in only if e not in specs]
        if unknown:
            raise DiagnoseError(f"unknown or already modelled effect {unknown[0]!r} "
                                f"(can try: {', '.join(specs)})")
        specs = {k: v for k, v in specs.items() if k in only}
    return specs


def diagnose(rec, rig, progress=None, fit_fraction=0.7, max_findings=3, effects=None, discover=None):
    """Diagnose recording ``rec`` against ``rig``; returns a :class:`Diagnosis`.

    Parameters
    ----------
    rec : Recording
    rig : Rig
    progress : callable(str), optional
        Receives progress lines.
    fit_fraction : float
        Share of the recording used for fitting; the rest is held out.
    max_findings : int
        At most this many effects are added to the improved model.
    effects : sequence of str, optional
        Only try these effects (default: the whole catalogue plus user terms with ``fit_grid``).
    discover : bool or None
        Term discovery from the residual (:mod:`.discover`): True always, False never, None
        (default) when the catalogue leaves a significant residual.
    """
    say = progress or (lambda msg: None)
    if rec.t.size < MIN_SAMPLES:
        raise DiagnoseError(f"recording {rec.name}: only {rec.t.size} samples, need at least {MIN_SAMPLES}")
    t_start = time.monotonic()
    specs = _specs_for(rig, effects)
    everything = _specs_for(rig)
    noise = quantisation_rms(rig)
    engine = Engine(rig, rec, specs, noise, fit_fraction, progress=say,
                    model_specs={k: v for k, v in everything.items() if not v.structural})
    check_recording_fits_rig(rec, engine.model_for(()))
    say(f"recording {rec.name}: {rec.duration:.1f} s at {1 / rec.dt:.0f} Hz, rig {rig.name} "
        f"({MODES[engine.model_for(()).mode]}); fitting the first {100 * fit_fraction:.0f} %")
    nominal = engine.nominal()
    model = nominal.model
    signals = model.signals()
    full_resid = nominal.holdout_residual
    win = localise.windows(rec.t, full_resid, signals, noise)
    reg = localise.regions(rec.t, rec.q, rec.u, full_resid, signals, model.mode)
    # Step 1: every applicable effect alone against the nominal refit.
    scored, skipped = [], {}
    applicable = []
    for name, spec in specs.items():
        why = catalogue.not_applicable(spec, model, engine.train)
        if why:
            skipped[name] = why
        else:
            applicable.append(name)
    for k, name in enumerate(applicable, 1):
        t0 = time.monotonic()
        cand = engine.fit((name,), nominal, grid_effect=name)
        ev = engine.evidence(cand, nominal)
        scored.append((name, cand, ev))
        say(f"[{k}/{len(applicable)}] {name}: held-out error {-100 * ev['heldout_improvement']:+.1f} %, "
            f"t {ev['heldout_t']:.1f}, dBIC {ev['delta_bic']:.0f} ({time.monotonic() - t0:.1f} s)")
    for name, why in skipped.items():
        say(f"skipped {name}: {why}")
    ranked = verdict.rank(scored)
    findings, ties, pairs = [], [], []
    base = nominal
    if not ranked and len(scored) >= 2:
        # No effect alone is a finding: two effects may only show together (e.g. one
        # hides the other's signature), so pairs are tried before giving up.
        pair, pairs = try_pairs(engine, nominal, scored, say)
        if pair:
            findings = pair
            base = pair[0][1]
    if ranked:
        best = ranked[0]
        findings.append(best)
        base = best[1]
        tied = [r for r in ranked[1:]
                if verdict.tie(best, r, signature_correlation(nominal, best[1], r[1], engine.weights))]
        ties = [[best[0], r[0]] for r in tied]
        # Step 2 tries every other effect with some support on the fit part: one effect can
        # hide another until it is modelled.
        rest = [r for r in scored if r[0] != best[0] and r not in tied
                and r[2]["fit_improvement"] >= verdict.MIN_FIT_FOR_SECOND_ROUND]
        # Step 2: greedy forward selection on top of the findings so far.
        while rest and len(findings) < max_findings:
            trials = []
            for name, _, _ in rest:
                cand = engine.fit(base.effects + (name,), base, grid_effect=name)
                ev = engine.evidence(cand, base)
                trials.append((name, cand, ev))
                say(f"  + {name} on top of {', '.join(base.effects)}: held-out error "
                    f"{-100 * ev['heldout_improvement']:+.1f} %")
            good = verdict.rank(trials)
            if not good:
                break
            findings.append(good[0])
            base = good[0][1]
            rest = [r for r in rest if r[0] != good[0][0] and any(g[0] == r[0] for g in good[1:])]
            if len(findings) >= max_findings:
                break
    disc = discovery.run(engine, base, rec, noise, discover, say)
    improved = disc.score
    improved_rig = discovery.improved_rig(improved, everything)
    result = _result(rec, rig, engine, nominal, improved, findings, ties, scored, skipped, everything,
                     win, reg, signals, noise, len(pairs))
    discovery.attach(result, disc)
    result["fit"]["pairs"] = pairs
    result["fit"]["seconds"] = float(time.monotonic() - t_start)
    closed = closed_loop_section(rec, {"rig file": rig, "nominal (refit)": model_rig(nominal, everything),
                                       "improved": improved_rig if improved.effects else None})
    if closed is not None:
        result["closed_loop"] = closed["json"]
    return Diagnosis(result, rec, engine.cut, nominal, improved, improved_rig, engine.weights, signals,
                     closed_loop=closed, discovery=disc)


#: When no effect alone is a finding, pairs among this many effects are tried (those that
#: alone lowered the fit-part error most): at most 6 pair fits.
PAIR_POOL = 4


def try_pairs(engine, nominal, scored, say):
    """Fit pairs of effects when none alone is a finding.

    Pairs are formed from the ``PAIR_POOL`` effects whose single fits lowered
    the fit-part error most.  A pair is accepted when, against the nominal
    refit, it meets every finding criterion (:func:`verdict.is_finding`)
    *and* each of its effects meets them on top of the other one alone (so
    neither rides on its partner).  The pair with the larger held-out gain
    wins.

    Returns
    -------
    findings : list of (name, Score, evidence)
        The accepted pair's two effects (stronger first; each with its
        evidence on top of the other, both with the pair's fitted model as
        ``Score``), or ``[]``.
    trials : list of dict
        Every pair tried: effects, whether accepted, held-out gain and ΔBIC
        against the nominal refit, and each member's held-out gain on top of
        the other.
    """
    pool = sorted(scored, key=lambda r: -r[2]["fit_improvement"])[:PAIR_POOL]
    alone = {name: cand for name, cand, _ in pool}
    trials, best = [], None
    for i, (a, cand_a, _) in enumerate(pool):
        for b, _, _ in pool[i + 1:]:
            pair = engine.fit((a, b), cand_a, grid_effect=b)
            ev = engine.evidence(pair, nominal)
            members = {a: engine.evidence(pair, alone[b]), b: engine.evidence(pair, alone[a])}
            ok = verdict.is_finding(ev) and all(verdict.is_finding(m) for m in members.values())
            trials.append({"effects": [a, b], "finding": bool(ok),
                           "heldout_improvement": float(ev["heldout_improvement"]),
                           "delta_bic": float(ev["delta_bic"]),
                           "member_heldout_improvement": {k: float(m["heldout_improvement"])
                                                          for k, m in members.items()}})
            say(f"  pair {a} + {b}: held-out error {-100 * ev['heldout_improvement']:+.1f} %, "
                f"dBIC {ev['delta_bic']:.0f}{' (finding)' if ok else ''}")
            if ok and (best is None or ev["heldout_improvement"] > best[1]["heldout_improvement"]):
                order = sorted(members, key=lambda k: -members[k]["heldout_improvement"])
                best = ([(k, pair, members[k]) for k in order], ev)
    return (best[0] if best else []), trials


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


def model_rig(score, specs):
    """The rig with the refit values and the fitted effects of ``score``."""
    effects = []
    for name in score.effects:
        term = score.model.terms[score.model.term_index(name)]
        effects.append({"name": name, **{k: _clean(score.values[f"{name}.{k}"], k, specs[name])
                                         for k in term.param_names}})
    nominal = {k: v for k, v in score.values.items() if k.split(".")[0] in ("actuator", "cart", "pendulum")
               and k != "pendulum.encoder_offset"}
    return score.model.rig_with(nominal, effects)


def _clean(value, key, spec):
    if key in spec.fixed:
        return float(int(round(value)))
    return float(value)


def _units(score, name):
    return dict(score.model.terms[score.model.term_index(name)].units)


def _finding_json(name, cand, ev, final, specs, engine):
    spec = specs[name]
    term = final.model.terms[final.model.term_index(name)]
    tau = float(np.mean([autocorrelation_time(final.train_residual[:, s]) for s in final.model.signals()]))
    params, stderr = {}, {}
    for key in term.param_names:
        full = f"{name}.{key}"
        params[key] = _clean(final.values[full], key, spec)
        if full in final.stderr:
            stderr[key] = float(final.stderr[full] * math.sqrt(tau))
        else:
            stderr[key] = 0.0  # held at its grid value (a count)
    units = _units(final, name)
    main = [k for k in term.param_names if k not in spec.fixed]
    shown = ", ".join(f"{k} = {params[k]:.3g} ± {stderr[k]:.2g} {units.get(k, '')}".strip() for k in main)
    extra = "".join(f", {k} = {params[k]:.0f}" for k in term.param_names if k in spec.fixed)
    summary = (f"{spec.words[0].upper()}{spec.words[1:]} ({shown}{extra}) cuts the held-out prediction "
               f"error by {100 * ev['heldout_improvement']:.0f} %; its signature: {spec.signature}.")
    evidence = {k: float(v) for k, v in ev.items() if not k.startswith("_")}
    return {"effect": name, "parameters": params, "stderr": stderr, "evidence": evidence,
            "summary": summary, "units": units}


def _result(rec, rig, engine, nominal, improved, findings, ties, scored, skipped, specs, win, reg,
            signals, noise, pairs_tried=0):
    cut = engine.cut
    noise_d = {SIGNALS[s]: float(noise[s]) for s in signals}
    nom_rms = _rms_dict(nominal.train_residual, signals)
    out_findings = [_finding_json(n, c, e, improved, specs, engine) for n, c, e in findings]
    candidates = []
    for name, cand, ev in scored:
        candidates.append({"effect": name, "finding": verdict.is_finding(ev),
                           "parameters": {k: float(v) for k, v in ev["_params"].items()},
                           "stderr": {k: float(v) for k, v in ev["_stderr"].items()},
                           "evidence": {k: float(v) for k, v in ev.items() if not k.startswith("_")}})
    for name, why in skipped.items():
        candidates.append({"effect": name, "finding": False, "skipped": why})
    hold_nom = _rms_dict(nominal.holdout_residual, signals, slice(cut, None))
    hold_imp = _rms_dict(improved.holdout_residual, signals, slice(cut, None))
    hold_ratio = max(hold_nom[k] / noise_d[k] for k in hold_nom)
    train_ratio = max(nom_rms[k] / noise_d[k] for k in nom_rms)
    if out_findings:
        text = "; ".join(f["summary"] for f in out_findings)
    elif max(hold_ratio, train_ratio) <= verdict.NOISE_FACTOR:
        text = verdict.NULL_VERDICT
    else:
        where = f", most {reg[0]['region']}" if reg else ""
        text = verdict.unexplained(max(hold_ratio, train_ratio), where, pairs_tried)
    tie_words = [{"effects": pair, "experiment": verdict.separating_experiment(pair[0], pair[1], specs)}
                 for pair in ties]
    refit_values = {k: float(v) for k, v in nominal.values.items()
                    if k.split(".")[0] in ("actuator", "cart", "pendulum")}
    rig_values = {k: float(nominal.model.free[k].nominal) for k in refit_values}
    return {
        "findings": out_findings,
        "indistinguishable": [list(p) for p in ties],
        "mismatch": {"windows": win, "regions": reg},
        "fit": {
            "verdict": text,
            "separating_experiments": tie_words,
            "nominal": {"parameters": refit_values, "rig_values": rig_values, "rms": nom_rms,
                        "noise_rms": noise_d,
                        "rms_over_noise": {k: nom_rms[k] / noise_d[k] for k in nom_rms}},
            "improved": {"effects": list(improved.effects),
                         "parameters": {k: float(v) for k, v in improved.values.items()
                                        if k.split(".")[0] in ("actuator", "cart", "pendulum")
                                        or k.split(".")[0] in improved.effects},
                         "rig_values": {k: float(p.nominal) for k, p in improved.model.free.items()
                                        if k.split(".")[0] in ("actuator", "cart", "pendulum")},
                         "rms": _rms_dict(improved.train_residual, signals)},
            "holdout": {"start": float(rec.t[cut]), "end": float(rec.t[-1]),
                        "nominal_rms": hold_nom, "improved_rms": hold_imp,
                        "improvement": float(1 - improved.holdout_cost / max(nominal.holdout_cost, 1e-300))},
            "candidates": candidates,
            "recording": {"name": rec.name, "duration": rec.duration, "rate_hz": 1 / rec.dt,
                          "rig": rig.name, "mode": MODES[nominal.model.mode]},
        },
    }
