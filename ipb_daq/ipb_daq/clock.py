"""Firmware clock -> host time, with drift correction.

The firmware stamps each sample with ``micros()`` (u32, wraps every 71.6
min; its resonator or crystal is off by up to some 1000 ppm).  The host
knows only when the bytes *arrived*, which is the sample time plus a
positive, jittery transport delay (UART, USB polling, the OS).  So the
earliest arrivals trace the true mapping: :class:`ClockMapper` keeps the
minimum of ``host - firmware`` per block of firmware time (the lower
envelope), fits a line through the block minima of a sliding window (the
slope is the drift) and maps a firmware time onto that line.  The mapped
stamp is the sample time plus the *minimum* transport delay, never later
than the arrival.
"""
import numpy as np
from ipb_msgs.errors import IpbError


class ClockError(IpbError, ValueError):
    """Bad mapper parameters."""


class ClockMapper:
    """Online lower-envelope linear fit of host time against firmware time.

    Parameters
    ----------
    window_s : float
        Firmware-time span of block minima in the fit [s].
    block_s : float
        Block length [s]; one minimum per block.
    reset_jump_s : float
        A firmware time running backwards, or jumping forward by more than
        this, is a firmware reset: the mapping starts over.
    """

    def __init__(self, window_s=20.0, block_s=0.25, reset_jump_s=60.0):
        if not (0 < block_s < window_s):
            raise ClockError("need 0 < block_s < window_s")
        self.window_s = float(window_s)
        self.block_s = float(block_s)
        self.reset_jump_us = int(reset_jump_s * 1e6)
        self.resets = 0
        self.held = 0  # stamps nudged forward to stay increasing
        self.reset()

    def reset(self):
        """Start over (new connection or firmware reset)."""
        self._raw = None
        self._fw_us = 0          # unwrapped firmware time [us]
        self._block_start = None
        self._block_min = None   # (fw_s, host - fw) of the running block
        self._minima = []        # completed blocks
        self._a = None           # fitted offset [s] at fw = self._t0
        self._b = 0.0            # fitted drift [s/s]
        self._t0 = 0.0
        self._last_out = -float("inf")

    @property
    def drift_ppm(self):
        """How much faster the firmware clock runs than the host's [ppm].

        The fitted slope is ``d(host - fw)/d fw = b``, so host/fw = 1 + b.
        """
        return (1.0 / (1.0 + self._b) - 1.0) * 1e6

    @property
    def unwrap_last_s(self):
        """Unwrapped firmware time of the last sample [s]."""
        return self._fw_us * 1e-6

    def unwrap(self, raw_us):
        """Unwrapped firmware time [us] of a raw u32 ``micros()`` value."""
        if self._raw is None:
            self._raw = raw_us
            self._fw_us = raw_us
            return self._fw_us
        delta = (raw_us - self._raw) & 0xFFFFFFFF
        if delta >= 1 << 31 or delta > self.reset_jump_us:
            self.resets += 1
            self.reset()
            return self.unwrap(raw_us)
        self._raw = raw_us
        self._fw_us += delta
        return self._fw_us

    def update(self, raw_us, host_s):
        """Feed one sample's firmware stamp and its arrival time; returns the mapped host time [s]."""
        fw_s = self.unwrap(raw_us) * 1e-6
        d = host_s - fw_s
        if self._block_start is None:
            self._block_start = fw_s
            self._t0 = fw_s
        if fw_s - self._block_start >= self.block_s:
            self._minima.append(self._block_min)
            self._block_start = fw_s
            self._block_min = None
            while self._minima and fw_s - self._minima[0][0] > self.window_s:
                self._minima.pop(0)
            self._fit()
        if self._block_min is None or d < self._block_min[1]:
            self._block_min = (fw_s, d)
        if self._a is None:
            # fewer than two blocks: no slope yet, offset = running minimum
            offset = min([m[1] for m in self._minima] + [self._block_min[1]])
        else:
            offset = self._a + self._b * (fw_s - self._t0)
        out = min(fw_s + offset, host_s)
        # While the envelope settles (first blocks) a better minimum moves the
        # mapping earlier; keep stamps strictly increasing for the consumers.
        if out <= self._last_out:
            out = self._last_out + 1e-6
            self.held += 1
        self._last_out = out
        return out

    def _fit(self):
        if len(self._minima) < 2:
            self._a = None
            return
        t = np.array([m[0] for m in self._minima]) - self._t0
        d = np.array([m[1] for m in self._minima])
        b, a = np.polyfit(t, d, 1)
        # the line must stay under every block minimum: lower it to touch the envelope
        a -= max(0.0, float(np.max((a + b * t) - d)))
        self._a, self._b = float(a), float(b)
