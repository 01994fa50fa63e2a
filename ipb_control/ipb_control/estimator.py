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

from ipb_msgs.velocity import FilteredDifference


class VelocityEstimator:
    """Turns (stamp, position, velocity-or-NaN) samples into full states (``filtered_difference``).

    Parameters
    ----------
    cutoff_hz : float
        Low-pass cut-off [Hz] of the differentiated velocity; ``inf`` = raw difference.
    """

    name = "filtered_difference"

    def __init__(self, cutoff_hz=80.0):
        if not cutoff_hz > 0:
            raise ValueError(f"cutoff_hz must be positive, got {cutoff_hz!r}")
        self.cutoff_hz = float(cutoff_hz)
        self.reset()

    def reset(self):
        """Forget the previous sample."""
        self._diff = FilteredDifference(self.cutoff_hz, n=2)
        self._t = None

    def prime(self, t, position, rates):
        """Continue as if the sample at ``t`` [s] had been ``position`` with ``rates`` estimated.

        A hand-over from another estimator: the next :meth:`update` filters
        from these rates instead of starting at zero.
        """
        self.reset()
        diff = self._diff
        # FilteredDifference (ipb_msgs.velocity, this project) keeps its last sample and rate here;
        # tests/test_control_estimators_kalman.py checks a primed filter continues as a warm one.
        diff._t, diff._q, diff._v = float(t), tuple(float(q) for q in position), tuple(float(v) for v in rates)
        self._t = float(t)

    def update(self, t, position, velocity, u_previous=0.0):
        """State ``[x, theta, x_dot, theta_dot]`` for the sample at stamp ``t`` [s].

        ``u_previous`` (the last command) is accepted for the estimators'
        common interface and not used: this estimator knows no model.

        Plain float arithmetic (numpy on 2-element arrays cost three times as much per sample).
        """
        x, theta = float(position[0]), float(position[1])
        if self._t is not None and t < self._t:
            self.reset()  # time went backwards (sim restart): start over
        self._t = t
        diff = self._diff.step(t, (x, theta))
        v = [float(m) if math.isfinite(m) else d for m, d in zip(velocity, diff)]
        return np.array([x, theta, v[0], v[1]])

    def describe(self):
        """One line: the estimator and its cut-off."""
        return f"filtered_difference (cut-off {self.cutoff_hz:g} Hz)"
