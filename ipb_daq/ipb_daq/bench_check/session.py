"""A driving session on the DAQ link that never leaves the motor driven.

:class:`BenchSession` decodes the telemetry, keeps every sample (firmware
time, counts, flags, the voltage in force) and plays voltage profiles with
the bridge's keep-alive (a SET_VOLTAGE every 20 ms of bench time, inside
the firmware's 50 ms watchdog).  A drive stops at its time, at its own
``until`` test, or when a limit switch is pressed or latched (the same
switches the controller's envelope trips on; the firmware also latches
them).  Leaving the session by any path - the end, an error, Ctrl-C, a link
that died - sends 0 V and BRAKE; if even that cannot reach the board, its
watchdog brakes within 50 ms of the last command.
"""
import math
import time

import numpy as np

from .. import protocol as P
from ..bridge_core import TelemetryDecoder
from ..conversions import CountScale
from .link import BenchLinkError

#: Flags that end a drive: a switch pressed or latched.
LIMIT_FLAGS = P.FLAG_LIMIT_LEFT | P.FLAG_LIMIT_RIGHT | P.FLAG_LATCH_LEFT | P.FLAG_LATCH_RIGHT


class BenchSession:
    """Samples and drives of one bench session.

    Parameters
    ----------
    link : BenchLink
        The byte pipe to the firmware.
    rig : Rig
        The rig the host believes (supply voltage, counts -> SI).
    keepalive_s : float
        Bench time between SET_VOLTAGE frames [s] (< the firmware's 50 ms watchdog).
    silence_s : float
        Wall time without a telemetry frame after which the DAQ counts as lost [s].
    """

    def __init__(self, link, rig, keepalive_s=0.02, silence_s=1.0):
        self.link, self.rig = link, rig
        self.scale = CountScale.from_rig(rig)
        self.decoder = TelemetryDecoder(self.scale)
        self.supply = float(rig.voltage_limit)
        self.keepalive_s, self.silence_s = float(keepalive_s), float(silence_s)
        self.volts = 0.0
        self.t = 0.0          # bench time of the last sample [s] (firmware clock, unwrapped)
        self._t0_us = None
        self._last_us = None
        self._wrap = 0
        self._cols = {k: [] for k in ("t", "cart", "pend", "flags", "limit_count", "u", "duty")}
        self.last = None      # last Telemetry
        self.wall_start = time.monotonic()
        self.bench_time_by_phase = {}

    # --- bytes ---------------------------------------------------------------
    def _send(self, command):
        self.link.write(P.pack_command(command))

    def _pump(self):
        """Read what arrived; returns the number of new samples (raises when silent too long)."""
        deadline = time.monotonic() + self.silence_s
        while True:
            samples = self.decoder.feed(self.link.read(), time.time())
            if samples:
                for s in samples:
                    self._append(s.telemetry)
                return len(samples)
            if time.monotonic() > deadline:
                self.safe_stop()
                raise BenchLinkError(f"DAQ on {self.link.name} stopped answering (no telemetry for "
                                     f"{self.silence_s:g} s); motor commanded to 0 V and braked")

    def _append(self, tel):
        if self._last_us is not None and tel.t_us < self._last_us:
            self._wrap += 1 << 32
        self._last_us = tel.t_us
        us = tel.t_us + self._wrap
        if self._t0_us is None:
            self._t0_us = us
        self.t = (us - self._t0_us) * 1e-6
        self.last = tel
        for key, value in (("t", self.t), ("cart", tel.count_cart), ("pend", tel.count_pend),
                           ("flags", tel.flags), ("limit_count", tel.limit_count), ("u", self.volts),
                           ("duty", tel.duty)):
            self._cols[key].append(value)

    # --- public ------------------------------------------------------------------
    def connect(self, timeout_s=1.0):
        """Wait for telemetry, then brake; raises :class:`BenchLinkError` if none comes."""
        silence, self.silence_s = self.silence_s, float(timeout_s)
        try:
            self._pump()
        except BenchLinkError:
            raise BenchLinkError(f"no DAQ telemetry on {self.link.name} within {timeout_s:g} s: not an ipb "
                                 f"DAQ, or its firmware is not running") from None
        finally:
            self.silence_s = silence
        self.safe_stop()

    def safe_stop(self):
        """0 V, then BRAKE (the firmware's watchdog keeps the brake on)."""
        self.volts = 0.0
        try:
            self._send(P.set_voltage(0.0, self.supply))
            self._send(P.brake())
        except BenchLinkError:
            pass  # the board's watchdog brakes 50 ms after the last command

    def clear_latch(self):
        """Release the firmware's limit latches."""
        self._send(P.clear_latch())

    def drive(self, profile, seconds, until=None, stop_on_limits=True, phase=None):
        """Play ``profile`` for ``seconds`` of bench time, then brake.

        Parameters
        ----------
        profile : float or callable(t_rel) -> float
            Voltage [V] (clamped to the supply) at bench time ``t_rel`` [s] since the start.
        seconds : float
            Longest duration [s].
        until : callable(session) -> bool, optional
            Stop as soon as it is true (checked at every sample).
        stop_on_limits : bool
            Stop when a switch is pressed or latched that was not at the start.
        phase : str, optional
            Bench time is added to ``bench_time_by_phase[phase]``.

        Returns
        -------
        (slice, str)
            The samples of this drive (indices into :meth:`columns`) and why it stopped:
            ``"time"``, ``"until"``, ``"limit"``.
        """
        func = profile if callable(profile) else (lambda _t, v=float(profile): v)
        self._pump()
        start_i, t0 = len(self._cols["t"]) - 1, self.t
        flags0 = self.last.flags & LIMIT_FLAGS
        sent = -math.inf
        reason = "time"
        try:
            while True:
                rel = self.t - t0
                if rel >= seconds:
                    break
                if until is not None and until(self):
                    reason = "until"
                    break
                if stop_on_limits and (self.last.flags & LIMIT_FLAGS) & ~flags0:
                    reason = "limit"
                    break
                v = max(-self.supply, min(self.supply, float(func(rel))))
                # a changing profile is sent at most every 4 ms, a constant one as the keep-alive
                if (v != self.volts and self.t - sent >= 0.004) or self.t - sent >= self.keepalive_s:
                    self.volts = v
                    self._send(P.set_voltage(v, self.supply))
                    sent = self.t
                self._pump()
        finally:
            self.safe_stop()
        if phase:
            self.bench_time_by_phase[phase] = self.bench_time_by_phase.get(phase, 0.0) + self.t - t0
        return slice(start_i, len(self._cols["t"])), reason

    def idle(self, seconds, phase=None):
        """Braked, collecting samples for ``seconds`` of bench time; returns their slice."""
        self.safe_stop()
        self._pump()
        start_i, t0 = len(self._cols["t"]) - 1, self.t
        while self.t - t0 < seconds:
            self._pump()
        if phase:
            self.bench_time_by_phase[phase] = self.bench_time_by_phase.get(phase, 0.0) + self.t - t0
        return slice(start_i, len(self._cols["t"]))

    def settle(self, max_s=3.0, still_counts=2, window_s=0.1):
        """Braked until the cart moved at most ``still_counts`` over ``window_s`` (at most ``max_s``)."""
        self.safe_stop()
        t0 = self.t
        n = max(2, int(round(window_s * 1000)))
        while self.t - t0 < max_s:
            self._pump()
            cart = self._cols["cart"]
            if self.t - t0 >= window_s and len(cart) > n and abs(cart[-1] - cart[-n]) <= still_counts:
                break

    def sample_count(self):
        """Samples kept so far (an index for a later :meth:`columns` slice)."""
        return len(self._cols["t"])

    def columns(self, part=slice(None)):
        """``{t, cart, pend, flags, limit_count, u, duty}`` arrays of the samples in ``part``.

        ``u`` is the voltage commanded when the sample arrived, ``duty`` what the firmware applied.
        """
        return {k: np.asarray(v[part], dtype=float if k in ("t", "u") else np.int64)
                for k, v in self._cols.items()}

    def positions(self, part=slice(None)):
        """``(t, x, theta, u)`` arrays [s, m, rad, V] in the rig's scale."""
        c = self.columns(part)
        x, th = self.scale.positions(c["cart"], c["pend"])
        return c["t"], np.asarray(x, dtype=float), np.asarray(th, dtype=float), c["u"]

    def applied_volts(self, part=slice(None)):
        """Armature voltage the driver applied [V]: duty x supply, 0 while braking (shorted)."""
        c = self.columns(part)
        braking = (c["flags"] & P.FLAG_BRAKING) != 0
        return np.where(braking, 0.0, c["duty"] / P.DUTY_MAX * self.supply)

    def link_stats(self):
        """Frames, losses, rejects and decode errors so far."""
        s = self.decoder.parser.stats
        return {"frames": s.frames_ok, "frames_lost": s.frames_lost, "rejected": s.rejected(),
                "decode_errors_cart": self.decoder.err_cart.total,
                "decode_errors_pendulum": self.decoder.err_pend.total,
                "firmware_rx_bad": self.decoder.rx_bad.total, "bench_time_s": self.t,
                "wall_time_s": time.monotonic() - self.wall_start}

    def save_bag(self, path):
        """Write the samples as a contract bag (joint states, the applied voltage), stamped on bench time."""
        from ipb_msgs import bag, contract
        t, x, th, _ = self.positions()
        u = self.applied_volts()
        with bag.BagWriter(path) as out:
            for k in range(t.size):
                out.write_joint_state(contract.JOINT_STATES, t[k] + 1.0, (x[k], th[k]))
                if k == 0 or u[k] != u[k - 1]:
                    out.write_float64(contract.MOTOR_VOLTAGE, t[k] + 1.0, u[k])

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.safe_stop()
        return False
