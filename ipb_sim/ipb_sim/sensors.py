"""What the bench's sensors report: quadrature encoder counts and limit switches.

Both encoders are incremental with ``counts_per_rev`` counts per turn after
x4 decoding (thesis table 4.1: 2500 PPR x4 = 10000).  The pivot encoder
zeroes at power-on with the pendulum hanging (theta = 0); the cart encoder
turns with the free pulley of radius ``cart_pulley_radius`` and is zeroed at
the track centre by calibration.  A count is the floor of the continuous
position in counts, as a real decoder reports it.
"""
import math

import numpy as np


class Encoders:
    """Quantisation of ``[x, theta]`` by the rig's two encoders.

    Parameters
    ----------
    rig : Rig
        Uses ``encoders.counts_per_rev`` and ``encoders.cart_pulley_radius``.
    """

    def __init__(self, rig):
        cpr = rig.encoders["counts_per_rev"]
        self.theta_step = 2 * math.pi / cpr  #: rad per count
        self.x_step = 2 * math.pi * rig.cart_pulley_radius / cpr  #: m per count

    def counts(self, q):
        """Integer counts ``(n, 2)`` [cart, pendulum] of positions ``q`` (n, 2) [m, rad]."""
        q = np.asarray(q, dtype=float)
        return np.floor(np.stack([q[..., 0] / self.x_step, q[..., 1] / self.theta_step],
                                 axis=-1)).astype(np.int64)

    def positions(self, counts):
        """Positions [m, rad] reported for integer ``counts`` (centre of the count cell)."""
        c = np.asarray(counts, dtype=float) + 0.5
        return np.stack([c[..., 0] * self.x_step, c[..., 1] * self.theta_step], axis=-1)

    def quantize(self, q):
        """``q`` as the encoders report it: ``positions(counts(q))``."""
        return self.positions(self.counts(q))

    @property
    def noise_rms(self):
        """RMS quantisation error ``step / sqrt(12)`` for [x m, theta rad]."""
        return np.array([self.x_step, self.theta_step]) / math.sqrt(12.0)


class LimitSwitches:
    """Switches at ``±track.length / 2``: pressed while the cart is at or beyond one."""

    def __init__(self, rig):
        self.half_length = rig.track["length"] / 2.0
        self.fixed = rig.cart_fixed

    def pressed(self, x):
        """``(left, right)`` booleans for cart position ``x`` [m]."""
        if self.fixed:
            return False, False
        return bool(x <= -self.half_length), bool(x >= self.half_length)
