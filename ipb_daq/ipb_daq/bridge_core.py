"""The bridge's logic without ROS: bytes in -> checked samples out, voltages -> commands.

:class:`TelemetryDecoder` turns the firmware's byte stream into
:class:`Sample` objects in contract units, stamped on the host clock; every
rejected chunk, sequence gap and firmware-side error is counted for the
diagnostics topic.  :class:`CommandPolicy` decides what goes to the firmware:
a SET_VOLTAGE for every voltage message and as a keep-alive while they are
fresh, one BRAKE when they go stale and then silence, so the firmware's 50 ms
watchdog brakes the cart if the bridge itself dies.
"""
import math
from dataclasses import dataclass

from ipb_msgs import contract

from . import protocol as P
from .clock import ClockMapper
from .conversions import WrapCounter
from ipb_msgs.velocity import FilteredDifference
from ipb_msgs.errors import IpbError


DIAGNOSTICS_TOPIC = "/ipb/daq/diagnostics"   #: diagnostic_msgs/DiagnosticArray, 1 Hz
CLEAR_LATCH_SERVICE = contract.DAQ_CLEAR_LATCH  #: std_srvs/Trigger: send CLEAR_LATCH

#: Counters whose increase between two diagnostics reports means trouble on the link.
TROUBLE_COUNTERS = ("parser_truncated", "parser_bad_crc", "parser_bad_type", "parser_bad_length",
                    "parser_oversize", "parser_frames_lost", "decode_errors_cart",
                    "decode_errors_pendulum", "firmware_rx_bad", "port_lost")


class BridgeError(IpbError, ValueError):
    """Bad bridge parameters."""


@dataclass(frozen=True)
class Sample:
    """One accepted telemetry frame in contract units."""

    stamp: float          #: host time of the sample [s] (firmware clock mapped, drift-corrected)
    position: tuple       #: (x [m], theta [rad])
    velocity: tuple       #: (x_dot [m/s], theta_dot [rad/s])
    limit_left: bool      #: left switch pressed
    limit_right: bool     #: right switch pressed
    telemetry: P.Telemetry


FLAG_NAMES = {P.FLAG_LIMIT_LEFT: "limit_left", P.FLAG_LIMIT_RIGHT: "limit_right",
              P.FLAG_LATCH_LEFT: "latch_left", P.FLAG_LATCH_RIGHT: "latch_right",
              P.FLAG_DRIVER_FAULT: "driver_fault", P.FLAG_WATCHDOG: "watchdog",
              P.FLAG_BRAKING: "braking", P.FLAG_HOMING: "homing", P.FLAG_HOMING_DONE: "homing_done"}


def flag_names(flags):
    """Names of the set FLAG_* bits, in bit order."""
    return [name for bit, name in sorted(FLAG_NAMES.items()) if flags & bit]


class TelemetryDecoder:
    """Byte stream -> :class:`Sample` list.

    Parameters
    ----------
    scale : ipb_daq.conversions.CountScale
        Counts -> metres / radians.
    velocity_cutoff_hz : float
        Cut-off of the filtered-difference velocity [Hz].
    clock : ClockMapper, optional
        Firmware -> host time mapping (default parameters if None).
    """

    def __init__(self, scale, velocity_cutoff_hz=50.0, clock=None):
        self.scale = scale
        self.parser = P.FrameParser()
        self.clock = clock or ClockMapper()
        self.velocity = FilteredDifference(velocity_cutoff_hz, n=2)
        self.err_cart = WrapCounter(16)
        self.err_pend = WrapCounter(16)
        self.rx_bad = WrapCounter(16)
        self.last = None
        self.connections = 0

    def reset_link(self):
        """A new connection: drop partial data, sequence, clock fit and filter history."""
        self.parser.resync()
        self.clock.reset()
        self.velocity.reset()
        for counter in (self.err_cart, self.err_pend, self.rx_bad):
            counter.reset()
        self.connections += 1

    def feed(self, data, host_time):
        """Consume bytes that arrived at ``host_time`` [s]; returns the accepted samples."""
        out = []
        for payload in self.parser.feed(data):
            t = P.unpack_telemetry(payload)
            resets = self.clock.resets
            stamp = self.clock.update(t.t_us, host_time)
            if self.clock.resets != resets:  # firmware rebooted: its counts restarted too
                self.velocity.reset()
            pos = self.scale.positions(t.count_cart, t.count_pend)
            vel = self.velocity.update(self.clock.unwrap_last_s, pos)
            self.err_cart.update(t.err_cart)
            self.err_pend.update(t.err_pend)
            self.rx_bad.update(t.rx_bad)
            sample = Sample(stamp, pos, (float(vel[0]), float(vel[1])),
                            t.has(P.FLAG_LIMIT_LEFT), t.has(P.FLAG_LIMIT_RIGHT), t)
            out.append(sample)
        if out:
            self.last = out[-1]
        return out

    def diagnostics(self):
        """Flat dict of counters and state for the diagnostics topic."""
        d = {f"parser_{k}": v for k, v in self.parser.stats.as_dict().items()}
        d.update(decode_errors_cart=self.err_cart.total, decode_errors_pendulum=self.err_pend.total,
                 firmware_rx_bad=self.rx_bad.total, clock_drift_ppm=round(self.clock.drift_ppm, 1),
                 clock_resets=self.clock.resets, connections=self.connections)
        if self.last is not None:
            t = self.last.telemetry
            d.update(flags=",".join(flag_names(t.flags)), duty=t.duty, limit_count=t.limit_count,
                     count_cart=t.count_cart, count_pendulum=t.count_pend)
        return d


class DiagnosticsJudge:
    """Level of a diagnostics report: 0 OK, 1 WARN, 2 ERROR (diagnostic_msgs values).

    Parameters
    ----------
    silence_timeout : float
        A connected port that delivered no telemetry frame for longer than
        this [s] is an ERROR (the firmware streams at 1 kHz; a hung board or
        a pty nobody writes to keeps the port open but silent).
    """

    def __init__(self, silence_timeout=0.5):
        self._previous = {}
        self.silence_timeout = float(silence_timeout)
        self._frames = None
        self._progress_at = None

    def _silent_for(self, values, now):
        """Seconds without a new frame (0 while frames arrive); needs ``parser_frames_ok`` and ``now``."""
        frames = values.get("parser_frames_ok")
        if now is None or frames is None:
            return 0.0
        if self._progress_at is None or frames != self._frames or not values.get("connected", False):
            self._frames, self._progress_at = frames, now
            return 0.0
        return now - self._progress_at

    def judge(self, values, now=None):
        """``(level, message)`` for the dict of :meth:`TelemetryDecoder.diagnostics` plus link state.

        ``now`` [s] (any monotonic clock) enables the silence check.
        """
        grew = [k for k in TROUBLE_COUNTERS
                if k in values and values[k] > self._previous.get(k, 0)]
        self._previous = {k: values[k] for k in TROUBLE_COUNTERS if k in values}
        flags = str(values.get("flags", "")).split(",")
        silent = self._silent_for(values, now)
        if not values.get("connected", False):
            return 2, "DAQ not connected"
        if silent > self.silence_timeout:
            return 2, f"DAQ port open but silent: no telemetry for {silent:.1f} s"
        if now is not None and values.get("parser_frames_ok") == 0:
            return 2, "DAQ port open but silent: no telemetry yet"
        if "driver_fault" in flags:
            return 2, "motor driver fault"
        if values.get("commanders"):
            return 2, f"{values['commanders']}: braked"
        problems = [f"{k} +" for k in grew]
        if "latch_left" in flags or "latch_right" in flags:
            problems.append("limit latched (call " + CLEAR_LATCH_SERVICE + ")")
        if "watchdog" in flags and not values.get("commands_stale", True):
            problems.append("firmware watchdog tripped while commanding")
        if problems:
            return 1, "; ".join(problems)
        return 0, "ok"


class CommandPolicy:
    """What to send to the firmware, and when.

    Parameters
    ----------
    supply_voltage : float
        Driver supply [V]; SET_VOLTAGE carries it so the firmware maps volts to duty.
    command_timeout : float
        A voltage older than this [s] is stale: send one BRAKE, then nothing.
    keepalive_period : float
        Resend the last fresh voltage this often [s] (< the firmware's 50 ms watchdog).
    """

    def __init__(self, supply_voltage, command_timeout=0.1, keepalive_period=0.02):
        if not supply_voltage > 0:
            raise BridgeError(f"supply_voltage must be > 0 V, got {supply_voltage!r}")
        if not 0 < keepalive_period < 0.05:
            raise BridgeError("keepalive_period must be in (0, 0.05) s, inside the firmware watchdog")
        if not command_timeout > 0:
            raise BridgeError("command_timeout must be > 0 s")
        self.supply = float(supply_voltage)
        self.timeout = float(command_timeout)
        self.keepalive = float(keepalive_period)
        self._volts = None
        self._received = -math.inf
        self._sent = -math.inf
        self.stale = True
        self.sent_commands = 0

    def _voltage_frame(self, now):
        self._sent = now
        self.sent_commands += 1
        return P.pack_command(P.set_voltage(self._volts, self.supply))

    def on_voltage(self, volts, now):
        """A voltage message [V] arrived at ``now`` [s]; returns the frame to send now."""
        if not math.isfinite(volts):
            volts = 0.0  # a NaN/inf command must not drive; 0 V coasts, the watchdog still runs
        self._volts = float(volts)
        self._received = now
        self.stale = False
        return self._voltage_frame(now)

    def brake(self, now):
        """Brake now and stay silent until the next voltage (the firmware watchdog holds the brake)."""
        self.stale = True
        self._received = -math.inf
        self.sent_commands += 1
        return P.pack_command(P.brake())

    def on_tick(self, now):
        """Periodic call; returns a frame to send, or None."""
        if self.stale:
            return None
        if now - self._received > self.timeout:
            self.stale = True
            self.sent_commands += 1
            return P.pack_command(P.brake())
        if now - self._sent >= self.keepalive - 1e-6:  # 1 us: timer jitter/rounding
            return self._voltage_frame(now)
        return None
