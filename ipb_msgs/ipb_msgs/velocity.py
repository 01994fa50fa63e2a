"""Velocity from quantised positions: a finite difference, low-pass filtered.

One implementation for every place that differentiates encoder positions: the
DAQ bridge, the simulated bench (which reports what the DAQ would) and the
controller (for JointStates without velocities).

``v_k = v_{k-1} + alpha_k (dq_k / dt_k - v_{k-1})`` with
``alpha_k = 1 - exp(-2 pi f_c dt_k)``: a first-order low-pass of cut-off
``f_c`` on the raw difference, exact for uneven sample spacing (``dt`` is the
firmware clock's, not the arrival time's).  The filter's group delay is
``1 / (2 pi f_c)`` plus half a sample; the raw difference alone would carry
one count per sample of noise (0.63 rad/s for 10000 counts/rev at 1 kHz).
"""
import math

import numpy as np
from .errors import IpbError


class VelocityError(IpbError, ValueError):
    """Bad filter parameters."""


class FilteredDifference:
    """Filtered-difference velocity of an n-vector position.

    Parameters
    ----------
    cutoff_hz : float
        Low-pass cut-off [Hz]; ``inf`` gives the raw difference.
    n : int
        Number of channels.
    """

    def __init__(self, cutoff_hz=50.0, n=2):
        if not cutoff_hz > 0:
            raise VelocityError(f"cutoff_hz must be > 0, got {cutoff_hz!r}")
        self.cutoff_hz = float(cutoff_hz)
        self.n = int(n)
        self.reset()

    def reset(self):
        """Forget the history (new connection)."""
        self._t = None
        self._q = None
        self._v = (0.0,) * self.n

    def step(self, t, q):
        """:meth:`update` on plain floats: ``q`` a sequence of n floats, returns a tuple.

        The per-sample path of the controller (a 2-vector at 1 kHz): numpy's
        per-call overhead on 2-element arrays was most of the estimator's cost.
        """
        q = tuple(float(x) for x in q)
        if self._t is None:
            self._t, self._q = t, q
            return self._v
        dt = t - self._t
        if dt <= 0:
            return self._v
        alpha = 1.0 if math.isinf(self.cutoff_hz) else 1.0 - math.exp(-2.0 * math.pi * self.cutoff_hz * dt)
        self._v = tuple(v + alpha * ((qk - q0) / dt - v) for v, qk, q0 in zip(self._v, q, self._q))
        self._t, self._q = t, q
        return self._v

    def update(self, t, q):
        """Feed position ``q`` [units] at firmware time ``t`` [s]; returns the velocity [units/s]."""
        return np.array(self.step(t, np.ravel(np.asarray(q, dtype=float))))
