"""Concealment criterion of the closed-loop suite cases: balancing KPIs against a twin run.

A student first judges a balancing run by its KPIs.  A hidden effect is
*concealed* when every KPI of the recording matches the same run of the
best nominal model (the case's true rig without the effect: same law, set
points, dither, pushes, jitter and seed) within ``Z_TOLERANCE`` standard
errors, the standard error of each KPI from its scatter over ``BLOCKS``
equal blocks of the recording (what a KPI measured on this run can be
trusted to).  KPIs (after the first 2 s, swing-ups after the catch):

``theta_rms``   RMS pendulum angle from upright [rad]
``x_err_rms``   RMS cart error from its set point [m]
``u_mean``      mean command [V] (a tilt or an offset shows here)
``u_rms``       RMS command [V]

Used by ``benchmarks/diagnose_suite_score.py`` (closed-loop half); the
recording side needs only the measured positions and the command, the set
point is the case's schedule.
"""
import math

import numpy as np

BLOCKS = 8
Z_TOLERANCE = 2.0
SETTLE_S = 2.0


def kpis_per_block(t, q, u, x_ref, start):
    """``{kpi: array (BLOCKS,)}`` from measured ``q`` (n, 2), command ``u`` and set point ``x_ref``."""
    sl = slice(start, None)
    dev = np.abs((q[sl, 1] - math.pi + math.pi) % (2 * math.pi) - math.pi)
    parts = {"theta_rms": dev ** 2, "x_err_rms": (q[sl, 0] - x_ref[sl]) ** 2, "u_mean": u[sl], "u_rms": u[sl] ** 2}
    out = {}
    for k, v in parts.items():
        b = np.array([np.mean(c) for c in np.array_split(v, BLOCKS)])
        out[k] = np.sqrt(b) if k.endswith("_rms") else b
    return out


def balance_start(q, rate):
    """First sample after which the pendulum stays within 30 deg of upright (plus ``SETTLE_S``)."""
    dev = np.abs((q[:, 1] - math.pi + math.pi) % (2 * math.pi) - math.pi)
    far = np.nonzero(dev > math.radians(30.0))[0]
    k = 0 if far.size == 0 else far[-1] + 1
    return int(k + SETTLE_S * rate)


def concealment(case, twin_rig=None):
    """``{"kpis": [{kpi, data, twin, z}], "concealed": bool}`` of a closed-loop suite case.

    The twin is the case's true rig without the effect, or ``twin_rig`` (e.g.
    the diagnosis's refit nominal rig: what a student's refit model predicts).
    """
    from dataclasses import replace

    from ipb_sim.diagnose.suite import RATE_HZ
    from ipb_control.suite_closed_loop import reference, simulate_case
    _, q, t, u, _ = simulate_case(case)
    twin = replace(case, effects=[], perturb=dict(case.perturb))
    _, q2, _, u2, _ = simulate_case(twin, plant_rig=twin_rig)
    x_ref = reference(case, t)
    start = max(balance_start(q, RATE_HZ), balance_start(q2, RATE_HZ))
    a = kpis_per_block(t, q, u, x_ref, start)
    b = kpis_per_block(t, q2, u2, x_ref, start)
    rows = []
    for k in a:
        se = float(np.std(a[k], ddof=1) / math.sqrt(BLOCKS))
        d = float(np.mean(a[k]) - np.mean(b[k]))
        rows.append({"kpi": k, "data": float(np.mean(a[k])), "twin": float(np.mean(b[k])),
                     "z": abs(d) / se if se > 0 else math.inf})
    return {"kpis": rows, "concealed": all(r["z"] <= Z_TOLERANCE for r in rows)}
