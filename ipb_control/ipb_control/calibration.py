"""Limit-switch homing (thesis section 4.3.5) as a pure state machine.

Sequence: drive left slowly until the left switch, brake for ``pause``,
drive right until the right switch, brake, then servo to the midpoint.
The track length is the distance between the two switch positions, in
metres and encoder counts; ``x_offset`` is what to add to the raw x so that
the centre is 0; the soft limits sit ``soft_margin`` inside each switch.

Every phase has a timeout; a timeout, a switch that is pressed on the wrong
side (motor polarity or switch wiring reversed), an implausible length or a
stale JointState aborts with the motor off and a message saying which.
"""
import math
from dataclasses import dataclass

from .calibration_result import CalibrationResult
from ipb_msgs.errors import IpbError

IDLE, SEEK_LEFT, PAUSE_LEFT, SEEK_RIGHT, PAUSE_RIGHT, CENTRE, DONE, ABORTED = (
    "idle", "seek_left", "pause_left", "seek_right", "pause_right", "centre", "done", "aborted")
FINISHED = (DONE, ABORTED)


class HomingError(IpbError, ValueError):
    """Bad homing configuration."""


@dataclass
class HomingConfig:
    """Homing settings (SI units).

    seek_voltage : magnitude [V] while seeking a switch.
    seek_timeout : longest time [s] to reach each switch.
    pause : braking time [s] at each switch (the thesis firmware waits 50 ms).
    centre_gain : proportional gain [V/m] of the return to centre.
    centre_voltage : largest voltage [V] while centring.
    centre_tolerance : position tolerance [m] at the centre.
    settle_speed : speed [m/s] below which the cart counts as stopped.
    centre_timeout : longest time [s] to settle at the centre.
    soft_margin : soft limit distance [m] inside each switch.
    min_length : shortest plausible track [m].
    stale_timeout : longest gap [s] between JointStates.
    metres_per_count : cart encoder resolution [m/count].
    """

    seek_voltage: float = 6.0
    seek_timeout: float = 60.0
    pause: float = 0.05
    centre_gain: float = 40.0
    centre_voltage: float = 6.0
    centre_tolerance: float = 0.002
    settle_speed: float = 0.005
    centre_timeout: float = 30.0
    soft_margin: float = 0.05
    min_length: float = 0.1
    stale_timeout: float = 0.5
    metres_per_count: float = 2 * math.pi * 0.006 / 10000

    def __post_init__(self):
        for key, value in vars(self).items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise HomingError(f"homing {key} must be a positive number, got {value!r}")


def config_for_rig(rig, seek_voltage=None, seek_speed=0.1, **overrides):
    """A :class:`HomingConfig` for ``rig``.

    The seek voltage (unless given) is the one giving a no-load cart speed
    of ``seek_speed`` [m/s], at most the rig's limit: the switch position is
    read one sample late, so the error is ``speed / rate`` (1 mm at 0.1 m/s
    and 100 Hz).  Each switch gets ``2 x`` the time to cross the whole track
    at the resulting speed plus 5 s.
    """
    act = rig.actuator
    travel = rig.track["length"] + 2 * rig.track["end_stop_margin"]
    if act is not None and act["type"] == "dc_motor":
        kt, kb, res, dm, r = (act[k] for k in ("torque_constant", "back_emf_constant", "resistance",
                                               "damping", "pulley_radius"))
        speed_per_volt = r * kt / (kt * kb + res * dm)
        v = seek_voltage if seek_voltage is not None else min(seek_speed / speed_per_volt,
                                                               rig.voltage_limit)
        timeout = 2 * travel / (speed_per_volt * v) + 5.0
    else:
        v = seek_voltage if seek_voltage is not None else min(1.0, rig.voltage_limit)
        timeout = 60.0
    options = {"seek_voltage": v, "seek_timeout": timeout, "centre_timeout": timeout,
               "centre_voltage": v,
               "metres_per_count": 2 * math.pi * rig.cart_pulley_radius / rig.encoders["counts_per_rev"]}
    options.update(overrides)
    return HomingConfig(**options)


class Homing:
    """The homing state machine; call :meth:`update` at a steady rate.

    Attributes: ``phase`` (module constants), ``message`` (human-readable),
    ``result`` (:class:`CalibrationResult` once done).
    """

    def __init__(self, config=None):
        self.config = config or HomingConfig()
        self.phase = IDLE
        self.message = "not started"
        self.result = None
        self.x_left = self.x_right = None
        self._phase_start = None
        self._last = None  # (now, x) for the speed estimate

    @property
    def finished(self):
        return self.phase in FINISHED

    def _enter(self, phase, now, message):
        self.phase, self._phase_start, self.message = phase, now, message

    def abort(self, now, message):
        """Stop with the motor off and ``message``."""
        self._enter(ABORTED, now, f"calibration aborted: {message}")
        return 0.0

    def update(self, now, x, left, right, state_age=0.0):
        """Voltage [V] for this cycle at monotonic ``now`` [s] with raw cart ``x`` [m].

        ``left``/``right`` are the switches, ``state_age`` [s] the age of
        the newest JointState (``x`` is None before the first).
        """
        c = self.config
        if self.finished:
            return 0.0
        if self.phase == IDLE:
            self._enter(SEEK_LEFT, now, "driving left to the left switch")
        if x is None or state_age > c.stale_timeout:
            return self.abort(now, f"no JointState for {state_age:.2f} s (> {c.stale_timeout:g} s)")
        speed = 0.0
        if self._last is not None and now > self._last[0]:
            speed = (x - self._last[1]) / (now - self._last[0])
        self._last = (now, x)
        elapsed = now - self._phase_start

        if self.phase == SEEK_LEFT:
            if right and not left:
                return self.abort(now, "right switch pressed while driving left "
                                       "(motor polarity or switch wiring reversed?)")
            if left:
                self.x_left = x
                self._enter(PAUSE_LEFT, now, f"left switch at raw x = {x:+.4f} m; braking")
                return 0.0
            if elapsed > c.seek_timeout:
                return self.abort(now, f"left switch not reached within {c.seek_timeout:.1f} s")
            return -c.seek_voltage
        if self.phase == PAUSE_LEFT:
            if elapsed >= c.pause:
                self._enter(SEEK_RIGHT, now, "driving right to the right switch")
            return 0.0
        if self.phase == SEEK_RIGHT:
            if right:
                self.x_right = x
                length = self.x_right - self.x_left
                shortest = max(c.min_length, 2 * c.soft_margin)
                if length <= shortest:
                    return self.abort(now, f"track length {length:.4f} m is implausible "
                                           f"(<= {shortest:g} m)")
                self._enter(PAUSE_RIGHT, now, f"right switch at raw x = {x:+.4f} m; braking")
                return 0.0
            if left and elapsed > c.seek_timeout / 2:
                return self.abort(now, "left switch still pressed while driving right "
                                       "(cart stuck or switch failed closed?)")
            if elapsed > c.seek_timeout:
                return self.abort(now, f"right switch not reached within {c.seek_timeout:.1f} s")
            return c.seek_voltage
        if self.phase == PAUSE_RIGHT:
            if elapsed >= c.pause:
                self._enter(CENTRE, now, "returning to the centre")
            return 0.0
        if self.phase == CENTRE:
            centre = 0.5 * (self.x_left + self.x_right)
            error = centre - x
            if abs(error) < c.centre_tolerance and abs(speed) < c.settle_speed:
                self._finish(now, centre)
                return 0.0
            if elapsed > c.centre_timeout:
                return self.abort(now, f"centre not reached within {c.centre_timeout:.1f} s "
                                       f"({error:+.4f} m away)")
            return max(-c.centre_voltage, min(c.centre_voltage, c.centre_gain * error))
        raise AssertionError(f"unknown phase {self.phase}")

    def _finish(self, now, centre):
        c = self.config
        length = self.x_right - self.x_left
        half = 0.5 * length - c.soft_margin
        self.result = CalibrationResult(track_length_m=length,
                                        track_length_counts=int(round(length / c.metres_per_count)),
                                        x_offset_m=-centre, soft_limits_m=(-half, half))
        self._enter(DONE, now, f"calibrated: track {length:.4f} m "
                               f"({self.result.track_length_counts} counts), "
                               f"offset {-centre:+.4f} m, soft limits +-{half:.4f} m")
