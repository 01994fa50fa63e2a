"""Relay-feedback recordings of a cart alone, written without ipb_sim (test/benchmark helper).

A lab's cart-only rig is often run in a loop: a relay with hysteresis drives
the cart towards a set point from its measured position (a force actuator,
150 Hz).  The plant is stable, but the command is a function of the measured
state, so the recording is closed loop.  This generator shares no code with
``ipb_sim``: its own equations, its own integrator (Kutta's third-order method,
8 sub-steps per sample), its own friction smoothing (``v / sqrt(v^2 + eps^2)``)
and its own encoder model (``floor`` of the count).

Cart: ``M x'' = gain u - b x' - F(x')`` with dry friction that depends on the
direction, ``F = F_plus`` moving towards +x and ``-F_minus`` moving towards -x:

    F(v) = (F_plus + F_minus) / 2 * s(v) + (F_plus - F_minus) / 2 * |s(v)|,
    s(v) = v / sqrt(v^2 + eps^2).

While the cart moves that is a symmetric friction of the mean plus a constant
force ``(F_minus - F_plus) / 2`` along +x; the relay reverses the cart
continually, so the recording shows both directions.

Relay: the command computed from sample ``k``'s reading acts from sample
``k + 1`` on (one sample of computation), ``+amplitude`` while the set point
minus the reading exceeds ``hysteresis``, ``-amplitude`` below ``-hysteresis``,
unchanged in between.
"""
import math

import numpy as np

#: Smoothing speed of the dry friction [m/s] (not ipb_sim's 5 mm/s tanh).
EPS = 0.002


def _s(v):
    return v / math.sqrt(v * v + EPS * EPS)


class RelayCart:
    """One relay-feedback run of a force-driven cart.

    Parameters
    ----------
    bench : dict
        ``cart_mass`` [kg], ``cart_viscous`` [N s/m], ``gain`` [N per command unit],
        ``u_max``, ``cpr`` and ``r_enc`` [m] (as ``independent_plant.CART_FORCE``).
    friction_plus, friction_minus : float
        Dry friction [N] moving towards +x and towards -x.
    """

    def __init__(self, bench, friction_plus, friction_minus, rate_hz=150.0, substeps=8):
        self.b = dict(bench)
        self.f_plus = float(friction_plus)
        self.f_minus = float(friction_minus)
        self.rate = float(rate_hz)
        self.sub = int(substeps)

    def accel(self, v, u):
        """Cart acceleration [m/s^2] at speed ``v`` [m/s] under command ``u``."""
        b = self.b
        s = _s(v)
        dry = 0.5 * (self.f_plus + self.f_minus) * s + 0.5 * (self.f_plus - self.f_minus) * abs(s)
        force = b["gain"] * min(max(u, -b["u_max"]), b["u_max"]) - b["cart_viscous"] * v - dry
        return force / b["cart_mass"]

    def _step(self, x, v, u):
        h = 1.0 / (self.rate * self.sub)
        for _ in range(self.sub):
            k1x, k1v = v, self.accel(v, u)
            k2x, k2v = v + 0.5 * h * k1v, self.accel(v + 0.5 * h * k1v, u)
            v3 = v - h * k1v + 2 * h * k2v
            k3x, k3v = v3, self.accel(v3, u)
            x += h / 6 * (k1x + 4 * k2x + k3x)
            v += h / 6 * (k1v + 4 * k2v + k3v)
        return x, v

    def record(self, set_point, amplitude=0.5, hysteresis=0.004):
        """``(t, q, u)`` of a run following ``set_point`` (n,) [m]: times, readings (n, 2), commands."""
        r = np.asarray(set_point, dtype=float)
        n = r.size
        res = 2 * math.pi * self.b["r_enc"] / self.b["cpr"]
        x = v = 0.0
        u = np.zeros(n)
        q = np.zeros((n, 2))
        level = 0.0
        for k in range(n):
            q[k, 0] = math.floor(x / res) * res
            u[k] = level  # computed from the previous reading
            e = r[k] - q[k, 0]
            if e > hysteresis:
                level = amplitude
            elif e < -hysteresis:
                level = -amplitude
            x, v = self._step(x, v, u[k])
        return np.arange(n) / self.rate, q, u


def set_point_steps(n, rate_hz, size=0.05, period_s=4.0):
    """Set point [m]: 0, then +-``size`` alternating every half ``period_s``."""
    t = np.arange(n) / rate_hz
    return np.where((t % period_s) < period_s / 2, size, -size)
