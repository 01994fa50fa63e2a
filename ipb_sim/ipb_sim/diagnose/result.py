"""The diagnosis as the JSON contract of ``ipb diagnose --json`` (issue 3), from the search's candidates.

::

    {"findings": [{"effect", "parameters", "stderr", "evidence", "summary"}, ...],
     "indistinguishable": [[NAME, NAME], ...],
     "mismatch": {"windows": [{"start", "end", "signal", "rms"}], "regions": [...]},
     "fit": {"verdict", "nominal": {..., "held": {name: reason}, "failure": text or null,
                         "failure_without_findings": text or null,
                         "pushes": [{"time" s, "rate_jump" rad/s}] (kicks.py)},
             "improved": {...}, "holdout": {...}, "candidates": [...],
             "failed_trials": [{"trial", "reason"}], "interrupted": stage (only when incomplete),
             "stretch": {"start", "end" s, "kept": {effect: why}, "skipped": {effect: why},
                         "findings": [effect]} or null (:mod:`.stretch`: a long recording's first search), ...},
     "complete": false when Ctrl-C stopped it after the nominal refit (:mod:`.pipeline`)}
"""

import math

import numpy as np

from ..dynamics import CART_ONLY
from . import guards, verdict
from .intervals import held_variance
from .model import MODES

SIGNALS = ("x", "theta")


def rms_dict(residual, signals, idx=slice(None)):
    """``{"x": m, "theta": rad}`` RMS of ``residual[idx]`` for the measured ``signals``."""
    return {SIGNALS[s]: float(np.sqrt(np.mean(residual[idx, s] ** 2))) for s in signals}


def model_rig(score, specs):
    """The rig with the refit values and the fitted effects of ``score``."""
    effects = []
    for name in score.effects:
        term = score.model.terms[score.model.term_index(name)]
        effects.append({"name": name, **{k: _clean(score.values[f"{name}.{k}"], k, specs[name])
                                         for k in term.param_names
                                         # a sparse effect's unused slots stay out of the rig
                                         if not (specs[name].sparse and score.values[f"{name}.{k}"] == 0.0)}})
    nominal = {k: v for k, v in score.values.items() if k.split(".")[0] in ("actuator", "cart", "pendulum")
               and k != "pendulum.encoder_offset"}
    return score.model.rig_with(nominal, effects)


def _clean(value, key, spec):
    if key in spec.fixed:
        return float(int(round(value)))
    return float(value)


def _units(score, name):
    return dict(score.model.terms[score.model.term_index(name)].units)


def finding_json(c, final, specs, engine):
    """JSON of finding ``c`` (a :class:`~.search.Candidate`), its parameters read from ``final``."""
    name, ev = c.name, c.evidence
    spec = specs[name]
    term = final.model.terms[final.model.term_index(name)]
    inflate = engine.stderr_inflation(final)  # correlation of the strided residual (.candidates)
    held = held_variance(engine, final)  # the held nominal parameters' rig tolerances (.intervals)
    params, stderr, parts = {}, {}, {"fit": {}, "held": {}}
    for key in term.param_names:
        full = f"{name}.{key}"
        params[key] = _clean(final.values[full], key, spec)
        if full in final.stderr:
            parts["fit"][key] = float(final.stderr[full] * inflate)
            parts["held"][key] = float(math.sqrt(held.get(full, 0.0)))
            stderr[key] = float(math.hypot(parts["fit"][key], parts["held"][key]))
        else:
            stderr[key] = 0.0  # held at its grid value (a count)
    units = _units(final, name)
    main = [k for k in term.param_names if k not in spec.fixed]
    shown = ", ".join(f"{k} = {params[k]:.3g} ± {stderr[k]:.2g} {units.get(k, '')}".strip() for k in main)
    extra = "".join(f", {k} = {params[k]:.0f}" for k in term.param_names if k in spec.fixed)
    if spec.describe is not None:  # sparse effects (slip events) show what happened
        params, stderr, shown = spec.describe(params, stderr, units)
        extra = ""
    summary = (f"{spec.words[0].upper()}{spec.words[1:]} ({shown}{extra}) cuts the held-out prediction "
               f"error by {100 * ev['heldout_improvement']:.0f} %; its signature: {spec.signature}.")
    out = {"effect": name, "parameters": params, "stderr": stderr, "evidence": _evidence_json(ev),
           "summary": summary, "units": units}
    if spec.describe is None:  # the two parts of each stderr: the fit's, the held parameters' (.intervals)
        out["stderr_parts"] = parts
    if name == "track_tilt" and final.model.mode == CART_ONLY:
        out.update(constant_force(final, params["angle"], stderr.get("angle", 0.0), ev,
                                  _dry_friction(final, inflate, held)))
    return out


#: How to tell the causes of a constant force on the cart apart (a cart-only recording cannot:
#: while the cart moves, each adds the same force; at rest the dry friction holds it in both).
CONSTANT_FORCE_EXPERIMENT = (
    "put a spirit level on the track (a tilt); with the cart clamped, measure the drive's output "
    "at 0 V input (an offset); on the levelled track, with the drive off, pull the cart at a slow "
    "steady speed each way with a spring scale (unequal friction needs unequal pulls)")


def unequal_friction(force, force_se, dry=None):
    """The dry friction in each direction that would make constant force ``force`` [N] (on +x).

    With symmetric dry friction ``F_c`` (``dry = (F_c, stderr)``, or none found), friction
    ``F_c - force`` moving towards +x and ``F_c + force`` towards -x add, while the cart moves,
    exactly the symmetric friction plus ``force``.  Friction cannot be negative, so when
    ``|force|`` exceeds ``F_c`` by more than two standard errors the recording rules that
    cause out.  Returns ``{"friction_plus", "friction_minus"}`` [N] or None (ruled out).
    """
    f_c, f_c_se = dry if dry is not None else (0.0, 0.0)
    if abs(force) - f_c > 2.0 * math.hypot(force_se, f_c_se):
        return None
    return {"friction_plus": float(max(f_c - force, 0.0)), "friction_minus": float(max(f_c + force, 0.0))}


def constant_force(final, angle, angle_se, ev, dry=None):
    """A cart-only track tilt in the words of what it is: a constant force on the cart.

    On a cart without a pendulum a tilt, an amplifier offset and friction unequal in the two
    directions all add one constant force (a pendulum's rest angle would show a tilt).  The
    motion fixes the force over the mass (and the drive gain over the mass): the force in N is
    for the rig's mass, the offset in V needs none.  ``dry`` is the symmetric cart Coulomb
    friction found beside it, ``(F_c, stderr)`` [N] (:func:`unequal_friction`).
    Returns ``{"constant_force": {"force" N (on +x), "stderr", "tilt", "amplifier_offset" V or
    None, "unequal_friction" {"friction_plus", "friction_minus"} N or None}, "summary", "experiment"}``.
    """
    core = final.model.plant.core
    weight = (core[7] + core[1]) * core[4]  # the translating mass's weight [N] (effects/track_tilt.py)
    force = -weight * math.sin(angle)
    se = weight * abs(math.cos(angle)) * angle_se
    act = final.model.rig.actuator or {}
    gain = final.values.get("actuator.gain", act.get("gain")) if act.get("type") == "force" else None
    offset = force / gain if gain else None
    offset_words = f"an amplifier offset of {offset:+.3g} V" if offset is not None else "an amplifier offset"
    split = unequal_friction(force, se, dry)
    if split is None:
        causes = (f"a track tilt of {math.degrees(angle):.2g} deg or {offset_words}; not friction unequal in "
                  f"the two directions, which would need a negative friction one way (the dry friction "
                  f"found is {dry[0] if dry else 0.0:.3g} N); this recording cannot tell the two apart")
    else:
        causes = (f"a track tilt of {math.degrees(angle):.2g} deg, {offset_words}, or friction unequal in the "
                  f"two directions ({split['friction_plus']:.3g} N moving towards +x, "
                  f"{split['friction_minus']:.3g} N towards -x); this recording cannot tell them apart")
    summary = (f"A constant force of {force:+.3g} ± {se:.2g} N on the cart (along +x, for the rig's cart "
               f"mass; the data fix force / mass): {causes}. It cuts the held-out prediction error by "
               f"{100 * ev['heldout_improvement']:.0f} %. To tell them apart: {CONSTANT_FORCE_EXPERIMENT}.")
    return {"constant_force": {"force": float(force), "stderr": float(se), "tilt": float(angle),
                               "amplifier_offset": None if offset is None else float(offset),
                               "unequal_friction": split},
            "summary": summary, "experiment": CONSTANT_FORCE_EXPERIMENT}


def _dry_friction(final, inflate, held):
    """``(F_c, stderr)`` [N] of the cart Coulomb friction in ``final``, or None when it has none."""
    full = "cart_coulomb_friction.force"
    if "cart_coulomb_friction" not in final.effects or full not in final.stderr:
        return None
    return float(final.values[full]), float(math.hypot(final.stderr[full] * inflate, math.sqrt(held.get(full, 0.0))))


def _evidence_json(ev):
    return {k: float(v) for k, v in ev.items() if not k.startswith("_")}


def _candidate_json(c):
    ev = c.evidence
    out = {"effect": c.name, "finding": c.is_finding,
           "parameters": {k: float(v) for k, v in ev["_params"].items()},
           "stderr": {k: float(v) for k, v in ev["_stderr"].items()},
           "evidence": _evidence_json(ev)}
    if ev.get("_at_lower_bound"):
        out["at_lower_bound"] = list(ev["_at_lower_bound"])
    if ev.get("_at_upper_bound"):
        out["at_upper_bound"] = list(ev["_at_upper_bound"])
    if ev.get("_implausible"):
        out["implausible"] = ev["_implausible"]
    return out


def _nominal_part(nominal, signals, noise_d, held, failure, alone=None):
    nom_rms = rms_dict(nominal.train_residual, signals)
    refit_values = {k: float(v) for k, v in nominal.values.items()
                    if k.split(".")[0] in ("actuator", "cart", "pendulum")}
    rig_values = {k: float(nominal.model.free[k].nominal) for k in refit_values}
    return {"parameters": refit_values, "rig_values": rig_values, "rms": nom_rms, "noise_rms": noise_d,
            "rms_over_noise": {k: nom_rms[k] / noise_d[k] for k in nom_rms},
            "held": dict(held), "failure": failure, "failure_without_findings": alone}


def build_result(diag_in, found, improved):
    """The JSON-contract dict.

    Parameters
    ----------
    diag_in : DiagnosisInputs
        Recording, rig, engine, nominal refit, specs, noise, mismatch windows
        and regions, and the refit guard's ``failure`` (``None`` when it fitted).
    found : SearchResult
    improved : Score
        The model with every finding.
    """
    d = diag_in
    rec, engine, nominal, signals = d.rec, d.engine, d.nominal, d.signals
    cut = engine.cut
    noise_d = {SIGNALS[s]: float(d.noise[s]) for s in signals}
    nominal_json = _nominal_part(nominal, signals, noise_d, engine.held, d.failure, d.failure_without_findings)
    meta = engine.rec.meta
    nominal_json["pushes"] = [{"time": float(t), "rate_jump": float(j)}
                              for t, j in zip(meta.get("kicks", ()), meta.get("kick_sizes", ()))]
    out_findings = [finding_json(c, improved, d.specs, engine) for c in found.findings]
    candidates = [_candidate_json(c) for c in found.scored]
    candidates += [{"effect": name, "finding": False, "skipped": why} for name, why in found.skipped.items()]
    hold_nom = rms_dict(nominal.holdout_residual, signals, slice(cut, None))
    hold_imp = rms_dict(improved.holdout_residual, signals, slice(cut, None))
    hold_ratio = max(hold_nom[k] / noise_d[k] for k in hold_nom)
    train_ratio = max(nominal_json["rms_over_noise"].values())
    if d.failure:
        text = guards.failed_verdict(d.failure)
    elif out_findings:
        text = "; ".join(f["summary"] for f in out_findings)
        if d.failure_without_findings:
            text += (" (the nominal model alone could not describe this recording: "
                     f"{d.failure_without_findings}; with these findings it does)")
    elif max(hold_ratio, train_ratio) <= verdict.NOISE_FACTOR:
        text = verdict.NULL_VERDICT
    else:
        where = f", most {d.regions[0]['region']}" if d.regions else ""
        text = verdict.unexplained(max(hold_ratio, train_ratio), where, len(found.pairs))
    tie_words = [{"effects": pair, "experiment": verdict.separating_experiment(pair[0], pair[1], d.specs)}
                 for pair in found.ties]
    return {
        "findings": out_findings,
        "indistinguishable": [list(p) for p in found.ties],
        "mismatch": {"windows": d.windows, "regions": d.regions},
        "fit": {
            "verdict": text,
            "separating_experiments": tie_words,
            "nominal": nominal_json,
            "improved": {"effects": list(improved.effects),
                         "parameters": {k: float(v) for k, v in improved.values.items()
                                        if k.split(".")[0] in ("actuator", "cart", "pendulum")
                                        or k.split(".")[0] in improved.effects},
                         "rig_values": {k: float(p.nominal) for k, p in improved.model.free.items()
                                        if k.split(".")[0] in ("actuator", "cart", "pendulum")},
                         "rms": rms_dict(improved.train_residual, signals)},
            "holdout": {"start": float(rec.t[cut]), "end": float(rec.t[-1]),
                        "nominal_rms": hold_nom, "improved_rms": hold_imp,
                        "improvement": float(1 - improved.holdout_cost / max(nominal.holdout_cost, 1e-300))},
            "candidates": candidates,
            "pairs": found.pairs,
            "head_to_head": found.head_to_head,
            "backward": found.backward,
            "failed_trials": list(found.failed),  # [{"trial", "reason"}]: fits that failed, skipped (.trials)
            "stretch": found.stretch.to_json() if found.stretch is not None else None,
            "recording": {"name": rec.name, "duration": rec.duration, "rate_hz": 1 / rec.dt,
                          "rig": d.rig.name, "mode": MODES[nominal.model.mode]},
        },
    }
