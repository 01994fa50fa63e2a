"""When the synthetic camera takes a frame and which plant state it shows.

Frames are taken on a fixed grid ``k / fps`` [s] of the plant's own time
stamps, so the camera follows simulated time at any speed-up.  A frame
stamped ``t_c`` shows the state at ``t_c - lag`` (interpolated between
plant samples): ``lag`` is latency injected on purpose, for testing the
vision-vs-encoder lag estimate.
"""
import math
from collections import deque

import numpy as np
from ipb_msgs.errors import IpbError


class CameraTimingError(IpbError, ValueError):
    """Impossible frame rate, lag or history length."""


class StateHistory:
    """Recent plant states ``[x, theta, x_dot, theta_dot]`` with linear interpolation in time.

    Parameters
    ----------
    horizon : float
        How much history to keep [s]; must exceed the injected lag.
    """

    def __init__(self, horizon=2.0):
        if horizon <= 0:
            raise CameraTimingError("horizon must be positive")
        self.horizon = float(horizon)
        self._t = deque()
        self._s = deque()

    def append(self, t, state):
        """Add the state at time ``t`` [s]; out-of-order samples are ignored."""
        if self._t and t <= self._t[-1]:
            return
        self._t.append(float(t))
        self._s.append(np.asarray(state, dtype=float))
        while self._t[-1] - self._t[0] > self.horizon:
            self._t.popleft()
            self._s.popleft()

    @property
    def latest(self):
        """Time of the newest sample [s], or None."""
        return self._t[-1] if self._t else None

    def at(self, t, max_gap=math.inf):
        """State at ``t`` [s], interpolated; None when ``t`` is outside the kept history.

        Also None when the samples around ``t`` are more than ``max_gap`` [s]
        apart (samples were lost): a straight line across the gap is a state
        the bench never was in.
        """
        if not self._t or t < self._t[0] or t > self._t[-1]:
            return None
        times = np.fromiter(self._t, float, len(self._t))
        i = int(np.searchsorted(times, t))
        if times[i] == t or i == 0:
            return self._s[i].copy()
        if times[i] - times[i - 1] > max_gap:
            return None
        w = (t - times[i - 1]) / (times[i] - times[i - 1])
        return (1.0 - w) * self._s[i - 1] + w * self._s[i]


class FrameClock:
    """Decides, as plant samples arrive, which frame is due (dropping frames it cannot make).

    Parameters
    ----------
    fps : float
        Frame rate [1/s].
    lag : float
        Injected latency [s] >= 0: the frame stamped ``t_c`` shows the state at ``t_c - lag``.
    """

    def __init__(self, fps=60.0, lag=0.0):
        if not fps > 0 or lag < 0 or not math.isfinite(lag):
            raise CameraTimingError("fps must be > 0 and lag >= 0")
        self.period = 1.0 / float(fps)
        self.lag = float(lag)
        self._next = None
        self.dropped = 0

    def due(self, t_latest):
        """Capture time [s] of the frame to take now that the plant reached ``t_latest``, or None.

        If several grid times passed since the last frame, only the newest is
        taken and the others count as dropped.
        """
        k = math.floor(t_latest / self.period + 1e-9)
        t_c = k * self.period
        if self._next is None:
            self._next = t_c
        if t_c < self._next - 1e-12:
            return None
        self.dropped += max(0, int(round((t_c - self._next) / self.period)))
        self._next = t_c + self.period
        return t_c

    def shown_time(self, t_capture):
        """Plant time [s] whose state the frame stamped ``t_capture`` shows."""
        return t_capture - self.lag
