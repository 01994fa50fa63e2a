"""Rate limiting of what the viewer forwards (pure).

The scene is sent at most ``max_rate`` times a second of the *data's* time
(stamps), so a 500 Hz joint-state stream becomes a <= 60 Hz scene however
fast or slow it arrives, and a bag played at any rate is decimated the same.
"""
import math

from ipb_msgs.errors import IpbError


class DecimateError(IpbError, ValueError):
    """A non-positive rate."""


class Decimator:
    """Pass a sample when at least ``1 / max_rate`` [s] of stamp time has gone by since the last passed.

    Parameters
    ----------
    max_rate : float
        Highest forwarded rate [Hz]; ``inf`` passes everything.
    """

    def __init__(self, max_rate=60.0):
        if not max_rate > 0:
            raise DecimateError(f"max_rate must be > 0 Hz, got {max_rate}")
        self.period = 0.0 if math.isinf(max_rate) else 1.0 / max_rate
        self._last = None

    def due(self, stamp):
        """True if the sample stamped ``stamp`` [s] is to be forwarded (then it counts as the last).

        A stamp earlier than the last passed one (a bag played again from the
        start, a restarted graph) starts over.
        """
        if self._last is not None and self._last <= stamp < self._last + self.period:
            return False
        self._last = stamp
        return True
