"""The KPIs of one step experiment on the lab panel (pure numpy).

A step experiment is a tap on the rod (:mod:`ipb_sim.nodes.plant_node`'s ``sim/tap``) while the
law balances, then a window of ``window_s`` seconds.  Its KPIs are the thesis's recovery KPIs
(section 5.2.1.1, :func:`ipb_control.kpi.recovery_kpis`) of the recovery from the tap's peak
deviation (the "initial deviation" of the thesis's test is the largest lean the tap caused):
rise (10-90 %), settling (5 %), overshoot past upright; the cart excursion and peak voltage
are over the whole window from the tap.  With them the chatter KPIs of the voltage over the
window (:func:`chatter_kpis`).
"""
import math

import numpy as np

from ipb_control.kpi import recovery_kpis


def chatter_kpis(t_u, u, resistance_ohm):
    """Chatter of a voltage record: RMS, total variation rate, sign changes, copper loss.

    The panel's own small version; ``ipb_control.kpi`` gains the project's (issue 22): swap
    this one call in :func:`step_kpis` for it once it is on main.

    Parameters
    ----------
    t_u, u : array
        Command times [s] and voltages [V] (at least two).
    resistance_ohm : float
        Armature resistance [ohm] (the rig's ``actuator.resistance``).

    Returns
    -------
    dict
        ``rms_v`` [V]; ``total_variation_v_per_s`` (sum of |dV| over the duration) [V/s];
        ``sign_changes_per_s`` [1/s]; ``copper_loss_w``: mean ``V^2 / R`` [W], the armature's
        I^2 R at stall (back-EMF neglected: an upper bound while the cart moves).
    """
    t_u = np.asarray(t_u, dtype=float).reshape(-1)
    u = np.asarray(u, dtype=float).reshape(-1)
    keep = np.isfinite(t_u) & np.isfinite(u)
    t_u, u = t_u[keep], u[keep]
    duration = float(t_u[-1] - t_u[0]) if t_u.size >= 2 else 0.0
    if duration <= 0:
        return {"rms_v": None, "total_variation_v_per_s": None, "sign_changes_per_s": None,
                "copper_loss_w": None}
    signs = np.sign(u[u != 0.0])
    return {"rms_v": float(np.sqrt(np.mean(u * u))),
            "total_variation_v_per_s": float(np.sum(np.abs(np.diff(u))) / duration),
            "sign_changes_per_s": float(np.count_nonzero(np.diff(signs)) / duration),
            "copper_loss_w": float(np.mean(u * u) / resistance_ohm)}


def step_kpis(t, theta, x, t_u, u, resistance_ohm):
    """KPIs of a step window: recovery from the peak lean, cart and voltage over the window.

    ``t``, ``theta`` [rad, pi upright], ``x`` [m] from the tap on; ``t_u``, ``u`` the commands.
    Returns :func:`ipb_control.kpi.recovery_kpis`'s dict (on the part from the peak) with
    ``peak_cart_excursion_m`` and ``peak_voltage_v`` over the whole window, ``peak_at_s`` (the
    peak's time after the tap) and the :func:`chatter_kpis`.
    """
    t, theta, x = (np.asarray(a, dtype=float).reshape(-1) for a in (t, theta, x))
    dev = np.abs(np.remainder(theta, 2 * math.pi) - math.pi)
    k = int(np.argmax(dev))
    if t.size - k < 2:
        k = max(0, t.size - 2)
    out = recovery_kpis(t[k:], theta[k:], x[k:])
    whole = recovery_kpis(t, theta, x, t_u, u)
    out.update(peak_cart_excursion_m=whole["peak_cart_excursion_m"], peak_voltage_v=whole["peak_voltage_v"],
               peak_at_s=float(t[k] - t[0]), window_s=float(t[-1] - t[0]), fallen=whole["fallen"])
    out.update(chatter_kpis(t_u, u, resistance_ohm))
    return out


class StepWindow:
    """Collects one step's samples from ``t0`` [s, sample stamps] for ``window_s`` seconds."""

    def __init__(self, t0, window_s, tap_rad_s, disturbance=None):
        self.t0, self.window_s, self.tap = float(t0), float(window_s), float(tap_rad_s)
        #: What started the step, in words (a tap, or a voltage pulse: its size and length).
        self.disturbance = disturbance or f"tap of {self.tap:+g} rad/s"
        self.states, self.volts = [], []

    def add_state(self, t, x, theta):
        if self.t0 <= t <= self.t0 + self.window_s:
            self.states.append((t, theta, x))

    def add_voltage(self, t, volts):
        if self.t0 <= t <= self.t0 + self.window_s:
            self.volts.append((t, volts))

    def done(self, t_latest):
        """True once a sample past the window's end was seen."""
        return t_latest is not None and t_latest > self.t0 + self.window_s

    def kpis(self, resistance_ohm):
        """:func:`step_kpis` of what was collected (None with fewer than 10 states)."""
        if len(self.states) < 10:
            return None
        t, theta, x = np.array(self.states).T
        t_u, u = np.array(self.volts).T if len(self.volts) >= 2 else (np.zeros(0), np.zeros(0))
        return step_kpis(t, theta, x, t_u, u, resistance_ohm)
