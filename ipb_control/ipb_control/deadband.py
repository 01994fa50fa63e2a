"""Compensation of the drive's dead band that a rig file gives (``voltage_deadzone``).

A drive with a dead band of half-width ``u0`` [V] moves the motor by
``sign(v) max(|v| - u0, 0)`` for a command ``v`` (:class:`ipb_sim.effects.deadzone.VoltageDeadzone`,
the static friction of the gearbox and the driver's threshold).  A linear law
balancing the pendulum asks for small voltages most of the time, which the dead
band swallows: on the emulated bench (0.5 V dead band) the LQR kept the pendulum
in a limit cycle of about 0.1 deg RMS, outside the thesis's 5 % settling band from
2 deg, and settled within 0.9 s once the dead band was taken away.

:class:`DeadbandCompensation` adds the dead band back: ``u + u0 clip(u / width, -1, 1)``.
Outside ``|u| >= width`` the drive then delivers exactly ``u``; inside, the ramp
keeps the command continuous (a jump of ``2 u0`` at every sign change of ``u``
would be chatter), and leaves a dead band of ``u0 width / (width + u0)``.
``ipb identify motor`` writes the dead band it measured into the rig, so a law
designed on an identified rig compensates it; a rig without the effect is
unchanged.
"""
import math

from ipb_msgs.errors import IpbError

#: The ramp's width as a fraction of the dead band: a residual dead band of u0/6, and a slope
#: of 6 near 0 V (the command's noise at rest, ~0.15 V RMS with the Kalman filter, stays well
#: inside the voltage limit).
WIDTH_FRACTION = 0.2


class DeadbandError(IpbError, ValueError):
    """A dead band or ramp width that is not a finite non-negative number of volts."""


class DeadbandCompensation:
    """The inverse of a drive's dead band, and the voltage the drive then delivers.

    Parameters
    ----------
    threshold : float
        Half-width of the drive's dead band ``u0`` [V]; 0 compensates nothing.
    width : float, optional
        Width of the ramp around 0 V [V]; default ``WIDTH_FRACTION * threshold``.
    """

    def __init__(self, threshold, width=None):
        if not (isinstance(threshold, (int, float)) and math.isfinite(threshold) and threshold >= 0):
            raise DeadbandError(f"dead band must be a finite voltage >= 0, got {threshold!r}")
        width = WIDTH_FRACTION * threshold if width is None else width
        if not (isinstance(width, (int, float)) and math.isfinite(width) and width >= 0):
            raise DeadbandError(f"dead band ramp width must be a finite voltage >= 0, got {width!r}")
        self.threshold = float(threshold)
        self.width = float(width)

    @classmethod
    def from_rig(cls, rig):
        """The compensation of ``rig``'s ``voltage_deadzone`` effect (threshold 0 without one)."""
        thresholds = [e.get("threshold", 0.0) for e in rig.effects if e.get("name") == "voltage_deadzone"]
        return cls(float(sum(thresholds)))

    def command(self, u):
        """The voltage to command [V] so that the drive delivers ``u`` [V]."""
        if self.threshold == 0.0 or u == 0.0:
            return u
        ramp = 1.0 if self.width == 0.0 else min(abs(u) / self.width, 1.0)
        return u + math.copysign(self.threshold * ramp, u)

    def delivered(self, v):
        """The voltage the drive delivers [V] for a command ``v`` [V] (the model's input)."""
        return math.copysign(max(abs(v) - self.threshold, 0.0), v)
