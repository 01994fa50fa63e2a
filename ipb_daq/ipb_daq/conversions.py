"""Encoder counts -> contract units (cart x [m], pendulum theta [rad]).

A count is the floor of the continuous position in counts (what an x4
decoder reports), so the unbiased position of count ``n`` is the centre of
its cell, ``(n + 0.5) * step`` - the same convention as
``ipb_sim.sensors.Encoders.positions``, so bench and simulator agree.
"""
import math
from dataclasses import dataclass
from ipb_msgs.errors import IpbError


class ConversionError(IpbError, ValueError):
    """Bad rig values or parameters for the count conversion."""


@dataclass(frozen=True)
class CountScale:
    """Counts -> ``[x m, theta rad]``.

    Parameters
    ----------
    counts_per_rev : int
        x4 counts per encoder revolution (thesis: 2500 PPR x4 = 10000).
    cart_pulley_radius : float
        Radius [m] of the pulley the cart encoder turns with.
    cart_zero : int
        Cart count at the track centre (x = 0) [counts].
    cart_sign, pendulum_sign : int
        +1 or -1: flips an encoder wired the other way round.
    """

    counts_per_rev: int
    cart_pulley_radius: float
    cart_zero: int = 0
    cart_sign: int = 1
    pendulum_sign: int = 1

    def __post_init__(self):
        if not (isinstance(self.counts_per_rev, int) and self.counts_per_rev > 0):
            raise ConversionError(f"counts_per_rev must be a positive integer, got {self.counts_per_rev!r}")
        if not (self.cart_pulley_radius > 0 and math.isfinite(self.cart_pulley_radius)):
            raise ConversionError(f"cart_pulley_radius must be > 0 m, got {self.cart_pulley_radius!r}")
        if self.cart_sign not in (1, -1) or self.pendulum_sign not in (1, -1):
            raise ConversionError("cart_sign and pendulum_sign must be +1 or -1")

    @classmethod
    def from_rig(cls, rig, **kwargs):
        """Scale of an ``ipb_msgs.rig.Rig`` (``encoders.counts_per_rev``, ``cart_pulley_radius``)."""
        return cls(int(rig.encoders["counts_per_rev"]), float(rig.cart_pulley_radius), **kwargs)

    @property
    def theta_step(self):
        """Pendulum angle per count [rad]."""
        return 2.0 * math.pi / self.counts_per_rev

    @property
    def x_step(self):
        """Cart travel per count [m]."""
        return 2.0 * math.pi * self.cart_pulley_radius / self.counts_per_rev

    def cart_position(self, count):
        """Cart x [m] of cart count ``count``."""
        return self.cart_sign * ((count - self.cart_zero) + 0.5) * self.x_step

    def pendulum_angle(self, count):
        """Pendulum theta [rad] of pendulum count ``count`` (0 counts = hanging at power-on)."""
        return self.pendulum_sign * (count + 0.5) * self.theta_step

    def positions(self, count_cart, count_pend):
        """``(x, theta)`` [m, rad]."""
        return self.cart_position(count_cart), self.pendulum_angle(count_pend)


class WrapCounter:
    """Unwraps a firmware counter that wraps at ``2**bits`` into a running total."""

    def __init__(self, bits=16):
        self.modulus = 1 << bits
        self.total = 0
        self._last = None

    def update(self, raw):
        """Feed the raw value; returns the increase since the previous one."""
        if self._last is None:
            self._last = raw
            return 0
        inc = (raw - self._last) % self.modulus
        self._last = raw
        self.total += inc
        return inc

    def reset(self):
        """Forget the last raw value (new connection); keeps the total."""
        self._last = None
