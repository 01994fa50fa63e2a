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

A third criterion, for effects that change a KPI of the true nominal twin:
*concealed by a KPI fit* when some nominal model without the effect, its
values inside the tolerance of what the rig file states (``TOLERANCE``),
reproduces every KPI of the recording within ``Z_TOLERANCE`` standard
errors (:func:`kpi_fit`) -- a student who tunes the rig file's values until
the simulated balancing run's KPIs match the recording's is satisfied, and
the effect stays hidden.

Used by ``benchmarks/diagnose_suite_score.py`` (closed-loop half); the
recording side needs only the measured positions and the command, the set
point is the case's schedule.
"""
import math

import numpy as np

from diagnose_concealment import signed_z, tolerance_search
from ipb_sim.diagnose.errors import DiagnoseError
from ipb_sim.plant import PlantError

BLOCKS = 8
Z_TOLERANCE = 2.0
SETTLE_S = 2.0

#: Multiplicative range [low, high] of the nominal values the KPI fit may tune, from how the
#: thesis obtained each value (the ``upgraded`` rig keeps the thesis's mechanics):
#: ``inertia_com`` 0.005 kg m^2 is given to one significant figure ("system inertia", table
#: 3.9; a uniform 0.085 kg, 0.517 m rod alone has 0.0019 kg m^2): +-25 %; B2 is hand-"fine
#: tuned" (table 3.8): x0.5-2; Ra (table 3.2) rises 0.39 %/K with the copper's temperature, so
#: +-10 % is a 25 K warm-up; Jm and Dm come from the grey-box motor fit (table 3.4), scaled by
#: the gear ratio squared, which neglects the gearbox's own inertia and friction: Jm +-15 %,
#: Dm x0.5-2 (both assumed, not measured).  Masses (weighed) and lengths are not tuned.
TOLERANCE = {
    "pendulum.inertia_com": (0.75, 1.25),
    "pendulum.viscous_friction": (0.5, 2.0),
    "actuator.resistance": (0.9, 1.1),
    "actuator.inertia": (0.85, 1.15),
    "actuator.damping": (0.5, 2.0),
}
#: Simulated twin runs one KPI fit may spend (each is one 20 s closed-loop run, ~1 s CPU).
KPI_FIT_MAX_RUNS = 150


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
    z = _kpi_z(a, b)
    rows = [{"kpi": k, "data": float(np.mean(a[k])), "twin": float(np.mean(b[k])), "z": z[k]} for k in a]
    return {"kpis": rows, "concealed": all(r["z"] <= Z_TOLERANCE for r in rows)}


def _kpi_z(a, b, signed=False):
    """``{kpi: z}`` of recording blocks ``a`` against twin blocks ``b``, standard errors from ``a``.

    ``|z|``, or with ``signed`` the sign of recording minus twin (1e6 standard errors when the
    recording's blocks do not scatter and the two differ).
    """
    out = {}
    for k in a:
        se = float(np.std(a[k], ddof=1) / math.sqrt(BLOCKS))
        d = float(np.mean(a[k]) - np.mean(b[k]))
        z = signed_z(d, se)
        out[k] = z if signed else abs(z)
    return out


def kpi_fit(case, base="upgraded", tolerance=None, max_runs=KPI_FIT_MAX_RUNS, progress=None):
    """Tune the rig file's nominal values (no effect) until its balancing run matches the case's KPIs.

    ``diagnose_concealment.tolerance_search`` over the factors of
    ``tolerance`` (default :data:`TOLERANCE`), starting at the rig file's
    values (a student does not know the case's true ones), on the KPI
    z-scores (standard errors from the recording's blocks only); one twin
    run per evaluation, at most ``max_runs``.

    Returns
    -------
    dict
        ``{"factors": {key: factor}, "z": {kpi: z}, "runs": int, "concealed": bool}``
        of the best twin found.
    """
    from dataclasses import replace

    from ipb_sim.diagnose.suite import RATE_HZ
    from ipb_control.suite_closed_loop import reference, simulate_case
    _, q, t, u, _ = simulate_case(case, base)
    x_ref = reference(case, t)
    start = balance_start(q, RATE_HZ)

    def z_of(factors):
        try:  # the case's schedule and seed on the rig file's values times ``factors`` (suite.true_rig)
            _, q2, _, u2, _ = simulate_case(replace(case, effects=[], perturb=dict(factors)), base)
        except (DiagnoseError, PlantError):  # the law lost the twin (envelope tripped, diverged)
            return None
        s0 = max(start, balance_start(q2, RATE_HZ))
        return _kpi_z(kpis_per_block(t, q, u, x_ref, s0), kpis_per_block(t, q2, u2, x_ref, s0), signed=True)

    say = None if progress is None else (lambda m: progress(f"  kpi fit {case.name}: {m}"))
    return tolerance_search(z_of, dict(TOLERANCE if tolerance is None else tolerance), None, max_runs, say)
