"""Steps in, identified rig and report out: the part of ``ipb identify motor`` after the experiment."""
import math

import numpy as np

from .compare import compare, rig_model, speed
from .errors import IdentifyError
from .fit import MotorFit
from .model_quantities import combinations, derived
from .report import identified_rig
from .split import scale_without_pendulum, split
from .steps import split_swinging, what_is_missing

#: A combination whose 95 % interval is wider than this share of its value counts as undetermined.
UNDETERMINED = 0.5


def _pendulum_attached(steps):
    return max(float(np.ptp(s.theta)) for s in steps) > 0.01


def identify(steps, rig, max_swing=math.radians(45), resistance=None, no_load_current=None,
             no_load_voltage=None, datasheet=None, source="recording", log=print):
    """Fit, split, compare; returns ``(doc, identified rig, held-out steps, plot models)``."""
    tau_guess = combinations(rig)["t_mech"]
    missing = what_is_missing(steps, tau_guess)
    if not steps:
        raise IdentifyError(missing[0])
    kept, discarded = split_swinging(steps, max_swing)
    if len(kept) < 4:
        raise IdentifyError(f"only {len(kept)} steps with the pendulum within {math.degrees(max_swing):.0f} deg "
                            f"({len(discarded)} discarded for swinging): hold the pendulum still or remove it")
    pendulum = _pendulum_attached(kept)
    fit_steps = [s for k, s in enumerate(kept) if k % 3 != 2]
    held_out = [s for k, s in enumerate(kept) if k % 3 == 2]
    log(f"... fitting {len(fit_steps)} steps ({len(held_out)} held out, {len(discarded)} discarded)")
    est = MotorFit(rig).fit(fit_steps, pendulum=pendulum)
    q = est.combinations()
    values = {k: v for k, (v, _) in q.items()}
    errors = {k: e for k, (_, e) in q.items()}
    notes = []
    scale_from = est.scale_from
    if not pendulum:
        k = scale_without_pendulum(values, rig, resistance, no_load_current, no_load_voltage)
        if k is None:
            notes.append("pendulum removed: b, c and Jm are scaled by the rig's moving mass (the encoders alone "
                         "see only b/M and c/M); give --resistance and --no-load-current, or hang the pendulum")
        else:
            scale_from = "no-load current with Ra"
            for key in ("b", "c"):
                values[key] *= k
                errors[key] *= k
            values["M_r"] = (rig.cart["mass"] + values["M_r"]) * k - rig.cart["mass"]
            values.update({kk: v for kk, v in derived(values["b"], values["c"], values["M_r"], rig,
                                                       values["u0"]).items() if kk in ("t_mech", "g")})
    undetermined = [f"{k} is not determined by this recording (95 % interval +-{1.96 * errors[k]:.3g} on "
                    f"{values[k]:.3g})" for k in ("b", "c", "M_r") if not errors[k] < UNDETERMINED * abs(values[k])]
    if undetermined or len(missing) and any("cannot" in m for m in missing):
        undetermined = missing + undetermined
    consts, split_notes = split(values, rig, resistance, no_load_current, no_load_voltage)
    notes += split_notes
    rig_out = identified_rig(rig, consts, values["u0"])
    rig_q = combinations(rig)
    models = {"fitted": (est.model_, est.values_), "rig file": rig_model(rig, pendulum)}
    if datasheet is not None:
        models["datasheet"] = rig_model(datasheet, pendulum)
    table = compare(models, held_out, values["t_mech"])
    steady = [{"volts": s.volts, "speed": float(np.mean(speed(s.x, s.dt)[int(0.7 * s.x.size):]))}
              for s in sorted(kept, key=lambda s: s.volts) if not s.cut]
    doc = {"rig": rig.name, "source": source, "scale_from": scale_from,
           "combinations": {k: {"value": values[k], "stderr": errors[k], "rig_file": rig_q[k]} for k in values},
           "constants": consts, "notes": notes, "undetermined": undetermined,
           "discarded": [f"step at {s.volts:+.2f} V (t = {s.t0:.2f} s) discarded: the pendulum swung "
                         f"{math.degrees(s.swing()):.0f} deg (over {math.degrees(max_swing):.0f})" for s in discarded],
           "held_out": {n: {"steady_pct": r["steady_pct"], "transient_pct": r["transient_pct"]}
                        for n, r in table.items()},
           "held_out_steps": table, "steady_speed": steady, "n_steps": len(fit_steps), "n_held_out": len(held_out),
           "residual_rms": est.residual_rms_}
    return doc, rig_out, held_out, models
