"""The simulated bench as its sensors and driver see it (pure, no ROS).

:class:`SimulatedBench` owns a :class:`~ipb_sim.plant.Plant`, advances it in
fixed samples of ``1 / rate`` seconds and reports what the DAQ would: encoder
positions (quantised), a filtered-difference velocity, limit switches, and the
unquantised truth.  The command hold rule is the firmware's: the last voltage
is held for at most ``command_timeout`` seconds, then the motor gets 0 V.
"""
from dataclasses import dataclass

import numpy as np

from ipb_msgs.errors import IpbError
from ipb_msgs.velocity import FilteredDifference

from .plant import Plant
from .sensors import Encoders, LimitSwitches


#: Largest voltage pulse accepted [V] and its longest duration [s] (the lab panel's disturbance).
MAX_PULSE_V = 24.0
MAX_PULSE_S = 2.0


class PulseError(IpbError, ValueError):
    """A voltage pulse that is not finite or outside ±MAX_PULSE_V, (0, MAX_PULSE_S] s."""


@dataclass
class Sample:
    """One sample of the simulated bench (SI units, contract order [x, theta])."""

    t: float
    position: np.ndarray
    velocity: np.ndarray
    true_position: np.ndarray
    true_velocity: np.ndarray
    limit_left: bool
    limit_right: bool
    voltage: float


class SimulatedBench:
    """Plant + encoders + switches + command hold, stepped at a fixed rate.

    Parameters
    ----------
    rig : Rig or str
        Rig or preset name.
    rate : float
        Sample rate [Hz] (500 by default, up to 1000).
    initial_state : sequence of 4 floats
        ``[x m, theta rad, x_dot m/s, theta_dot rad/s]``.
    command_timeout : float
        Longest a voltage is held without a new command [s].
    compiled : bool
        Use the numba integrator.  Off by default: one sample at a time the
        plain-Python step costs ~0.1 ms (5 % of a core at 500 Hz) and starts
        at once, where compiling takes ~5 s.
    """

    def __init__(self, rig="thesis", rate=500.0, initial_state=(0.0, 0.0, 0.0, 0.0),
                 command_timeout=0.05, compiled=False):
        if not 0 < rate <= 5000:
            raise ValueError(f"rate must be in (0, 5000] Hz, got {rate}")
        self.plant = Plant(rig, compiled=compiled)
        self.dt = 1.0 / rate
        self.state = np.asarray(initial_state, dtype=float).copy()
        self.plant._state(self.state)  # validates
        self.encoders = Encoders(self.plant.rig)
        self.switches = LimitSwitches(self.plant.rig)
        # one pivot count over 2 ms is 0.31 rad/s: filtered like the DAQ bridge (50 Hz)
        self.velocity = FilteredDifference(cutoff_hz=50.0, n=2)
        self.command_timeout = float(command_timeout)
        self.t = 0.0
        self._u = 0.0
        self._u_time = -np.inf
        #: Samples that got 0 V because the last command was older than ``command_timeout``.
        self.timeouts = 0
        self._pulse, self._pulse_end = 0.0, -np.inf

    def pulse(self, volts, duration):
        """Add ``volts`` [V] to the motor's voltage for the next ``duration`` [s] of sim time.

        A disturbance at the driver's input (the lab panel's "voltage pulse"): it adds to
        whatever the controller commands (or to the 0 V of a stale command) and the sum is
        saturated at the rig's supply like any command.  A new pulse replaces a running one.
        """
        volts, duration = float(volts), float(duration)
        if not abs(volts) <= MAX_PULSE_V:  # also NaN
            raise PulseError(f"pulse of {volts!r} V refused (at most ±{MAX_PULSE_V:g} V)")
        if not 0.0 < duration <= MAX_PULSE_S:
            raise PulseError(f"pulse of {duration!r} s refused (more than 0, at most {MAX_PULSE_S:g} s)")
        self._pulse, self._pulse_end = volts, self.t + duration - 1e-9

    def command(self, volts, t):
        """A voltage command received at sim time ``t`` [s]."""
        self._u = float(volts)
        self._u_time = float(t)

    def command_timed_out(self):
        """True once a command was received and then none came for ``command_timeout``."""
        return bool(np.isfinite(self._u_time) and self.t - self._u_time > self.command_timeout + 1e-9)

    def applied_voltage(self):
        """What the motor gets now: the held command, or 0 V once it is stale."""
        held = 0.0 if self.t - self._u_time > self.command_timeout + 1e-9 else self._u
        if self.t < self._pulse_end:
            held += self._pulse
        return float(self.plant.saturate(held)) if held else 0.0

    def advance(self):
        """Step one sample period and return the new :class:`Sample`."""
        u = self.applied_voltage()
        if np.isfinite(self._u_time) and self._u != 0.0 and self.t - self._u_time > self.command_timeout + 1e-9:
            self.timeouts += 1
        self.state = self.plant.step(self.state, u, self.dt)
        self.t += self.dt
        return self._sample(u)

    def _sample(self, u):
        """The :class:`Sample` of the current state (feeds the velocity filter once)."""
        q = self.plant.measure(np.array([self.t]), self.state[None, :])[0]
        measured = self.encoders.quantize(q)
        left, right = self.switches.pressed(self.state[0])
        return Sample(t=self.t, position=measured, velocity=self.velocity.update(self.t, measured),
                      true_position=self.state[:2].copy(), true_velocity=self.state[2:].copy(),
                      limit_left=left, limit_right=right,
                      voltage=u)
