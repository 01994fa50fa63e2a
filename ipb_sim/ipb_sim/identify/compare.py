"""Models against measured held-out steps: steady-state and transient speed errors (thesis table 3.7).

For each step the model runs open loop from the step's first measured
state with the applied voltage.  The steady-state error is that of the mean
speed over the step's last 30 %; the transient error is the RMS speed error
over its first three time constants; both in % of the measured steady speed.
"""
import numpy as np

from ..diagnose.model import FitModel
from .fit import force_rig, simulate_force_model
from .model_quantities import combinations


def speed(x, dt, window=9):
    """Cart speed [m/s]: central difference over ``window`` samples."""
    h = window // 2
    v = np.full(x.size, np.nan)
    v[h:-h] = (x[2 * h:] - x[:-2 * h]) / (2 * h * dt)
    v[:h], v[-h:] = v[h], v[-h - 1]
    return v


def step_errors(step, x_model, tau):
    """``(steady %, transient %)`` of a model's ``x_model`` on ``step``."""
    vm, vp = speed(step.x, step.dt), speed(x_model, step.dt)
    n = step.x.size
    late = slice(int(0.7 * n), n)
    ss_meas = float(np.mean(vm[late]))
    ss = 100.0 * abs(np.mean(vp[late]) - ss_meas) / abs(ss_meas)
    early = slice(0, max(5, min(n, int(3 * tau / step.dt))))
    tr = 100.0 * float(np.sqrt(np.mean((vp[early] - vm[early]) ** 2))) / abs(ss_meas)
    return ss, tr


def rig_model(rig, pendulum=True):
    """``(FitModel, values)`` of a dc_motor rig's own motor (its dead band, if any)."""
    u0 = combinations(rig)["u0"]
    model = FitModel(force_rig(rig, pendulum, u0))
    return model, {}


def compare(models, held_out, tau):
    """``{name: {"steady_pct", "transient_pct", "per_step"}}`` for ``models`` = {name: (FitModel, values)}."""
    out = {}
    for name, (model, values) in models.items():
        rows = []
        for s in held_out:
            pred = simulate_force_model(model, values, s)
            ss, tr = step_errors(s, pred[:, 0], tau)
            rows.append({"volts": s.volts, "steady_pct": ss, "transient_pct": tr})
        out[name] = {"steady_pct": float(np.mean([r["steady_pct"] for r in rows])) if rows else float("nan"),
                     "transient_pct": float(np.mean([r["transient_pct"] for r in rows])) if rows else float("nan"),
                     "per_step": rows}
    return out
