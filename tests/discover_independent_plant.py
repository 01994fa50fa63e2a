"""An independently written cart-pendulum generator for the term-discovery benchmark (no ipb_sim import).

Written from the thesis's equations (Lagrange, cart + pendulum on a DC gear
motor with the armature inductance neglected) and the values of table 3.2 /
3.4 / 3.8 / 3.9 / 4.1 of the thesis (as the rig file quotes them), with its
own choices everywhere the project's plant makes one: scipy's adaptive
``solve_ivp`` (DOP853, rtol 1e-10) over each zero-order-hold interval instead of
fixed-step RK4, its own random voltage-step and release-angle generator,
floor quantisation of the encoder counts (the project reports the cell
centre), no stamp jitter, and the hidden force written here as plain Python.

``record(case) -> (t [s], q (n, 2) [m, rad], u [V])`` at 500 Hz.
"""
import math

import numpy as np
from scipy.integrate import solve_ivp

G = 9.81
M_CART = 0.7087
M_PEND, L_COM, I_COM = 0.085, 0.2585, 0.005
B_CART, B_PEND = 0.001, 0.0008
KT, KB, RA, JM, DM, R_PULLEY = 0.7007, 0.7007, 4.5562, 0.011355, 0.0074356, 0.006
COUNTS = 10000
RATE = 500.0

#: Cases: hidden generalised force ``hidden(x, th, xd, thd, u) -> (F, tau)`` and the truth to score.
CASES = [
    {"name": "pivot_spring", "group": "library", "family": "pivot_spring", "on": "pivot",
     "coefficient": -0.015, "hidden": lambda x, th, xd, thd, u: (0.0, -0.015 * th), "swing": True, "steps": True},
    {"name": "cart_spring", "group": "library", "family": "cart_spring", "on": "cart", "coefficient": -1.5,
     "hidden": lambda x, th, xd, thd, u: (-1.5 * x, 0.0), "swing": False, "steps": True},
    {"name": "cos_theta_damping", "group": "library", "family": "angle_dependent_pivot_damping", "on": "pivot",
     "coefficient": -0.002, "hidden": lambda x, th, xd, thd, u: (0.0, -0.002 * math.cos(th) * thd),
     "swing": True, "steps": True},
    {"name": "pivot_detent", "group": "outside",
     "hidden": lambda x, th, xd, thd, u: (0.0, -3e-4 * math.tanh(th / 0.005)), "swing": True, "steps": True},
    {"name": "belt_ripple", "group": "outside",
     "hidden": lambda x, th, xd, thd, u: (0.05 * math.sin(2 * math.pi * x / 0.004), 0.0), "swing": False,
     "steps": True},
    {"name": "null", "group": "null", "hidden": lambda x, th, xd, thd, u: (0.0, 0.0), "swing": True,
     "steps": True},
]


def _rhs(hidden):
    m_eff = M_CART + JM / R_PULLEY ** 2
    J = I_COM + M_PEND * L_COM ** 2
    ml = M_PEND * L_COM

    def f(_t, s, u):
        x, th, xd, thd = s
        motor = KT / (RA * R_PULLEY) * u - (KT * KB / RA + DM) / R_PULLEY ** 2 * xd
        fh, th_h = hidden(x, th, xd, thd, u)
        F = motor - B_CART * xd + fh + ml * math.sin(th) * thd ** 2
        tau = -B_PEND * thd + th_h - ml * G * math.sin(th)
        a11, a12, a22 = m_eff + M_PEND, ml * math.cos(th), J
        det = a11 * a22 - a12 * a12
        return [xd, thd, (a22 * F - a12 * tau) / det, (a11 * tau - a12 * F) / det]
    return f


def _input(n, rng, steps):
    u = np.zeros(n)
    if not steps:
        return u
    k = int(0.4 * RATE)
    while k < n:
        hold = int(rng.uniform(0.8, 2.2) * RATE)
        u[k:k + hold] = rng.choice([-1.0, 1.0]) * rng.uniform(2.5, 5.5) * (rng.random() > 0.15)
        k += hold
    return u


def record(case, duration=16.0, seed=11):
    """``(t, q, u)`` of ``case``: 500 Hz samples, quantised encoders, the input held per sample."""
    rng = np.random.default_rng(seed + sum(map(ord, case["name"])))
    n = int(duration * RATE)
    t = np.arange(n) / RATE
    u = _input(n, rng, case["steps"])
    s = [0.0, rng.uniform(0.7, 1.1) * rng.choice([-1, 1]) if case["swing"] else 0.0, 0.0, 0.0]
    f = _rhs(case["hidden"])
    out = np.empty((n, 4))
    out[0] = s
    for k in range(n - 1):
        sol = solve_ivp(f, (t[k], t[k + 1]), s, method="DOP853", rtol=1e-10, atol=1e-12, args=(u[k],))
        s = sol.y[:, -1]
        out[k + 1] = s
    cart_step = 2 * math.pi * R_PULLEY / COUNTS
    pend_step = 2 * math.pi / COUNTS
    q = np.column_stack([np.floor(out[:, 0] / cart_step) * cart_step,
                         np.floor(out[:, 1] / pend_step) * pend_step])
    return t, q, u
