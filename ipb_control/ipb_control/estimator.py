"""Velocity estimate for JointStates that carry positions only.

The DAQ may publish positions without velocities (``velocity`` empty, NaN in
:func:`ipb_msgs.convert.joint_state_to_arrays`).  Then the rate is the finite
difference of consecutive samples, using their stamps, through a first-order
low-pass of cut-off ``cutoff_hz`` (quantised encoder differences are noisy:
one count over 2 ms is 9.4 mm/s of cart speed on the thesis rig).
Velocities present in the message are used as they are.
"""
import math

import numpy as np


class VelocityEstimator:
    """Turns (stamp, position, velocity-or-NaN) samples into full states.

    Parameters
    ----------
    cutoff_hz : float
        Low-pass cut-off [Hz] of the differentiated velocity; ``inf`` = raw difference.
    """

    def __init__(self, cutoff_hz=80.0):
        if not cutoff_hz > 0:
            raise ValueError(f"cutoff_hz must be positive, got {cutoff_hz!r}")
        self.cutoff_hz = float(cutoff_hz)
        self.reset()

    def reset(self):
        """Forget the previous sample."""
        self._t = None
        self._q = None
        self._v = np.zeros(2)

    def update(self, t, position, velocity):
        """State ``[x, theta, x_dot, theta_dot]`` for the sample at stamp ``t`` [s]."""
        q = np.asarray(position, dtype=float)
        v_meas = np.asarray(velocity, dtype=float)
        have = np.isfinite(v_meas)
        v = self._v.copy()
        if self._t is not None and t > self._t:
            dt = t - self._t
            raw = (q - self._q) / dt
            alpha = 1.0 if math.isinf(self.cutoff_hz) else 1.0 - math.exp(-2 * math.pi * self.cutoff_hz * dt)
            v = v + alpha * (raw - v)
        elif self._t is not None and t < self._t:
            v = np.zeros(2)  # time went backwards (sim restart): start over
        v = np.where(have, v_meas, v)
        self._t, self._q, self._v = t, q, v
        return np.array([q[0], q[1], v[0], v[1]])
