"""Pacing a fixed-step simulation against the wall clock, honestly (pure, no ROS).

A paced plant must publish sample ``k`` at wall time ``t0 + k dt / scale``.
When the process is late (a loaded machine), the old plant node caught up in
bursts of up to 50 samples and then kept bursting: the controller received
states 100 ms at a time and answered only the newest, and a 10 s run took
longer than 10 s but nobody said so (issue 11: 6.1 s simulated in a 10 s
run).  :class:`Pacer` allows a short burst (``max_lag`` of sim time, a
scheduler hiccup) and beyond that *slows the sim clock uniformly*: the
anchor moves forward, so the physics is never skipped, samples stay evenly
spaced in sim time, and the run reports how much slower than real time it
ran (:attr:`realtime_factor`) and how many samples left late.
"""
import math


class Pacer:
    """Which samples are due now, with a bounded catch-up and a slipping clock.

    Parameters
    ----------
    dt : float
        Sample period of the simulation [s of sim time].
    time_scale : float
        Sim seconds per wall second wanted (1: real time).
    max_lag : float
        Longest backlog caught up in a burst [s of sim time]; a longer one
        slips the clock.
    window : float
        Wall time over which :attr:`recent_factor` is measured [s].
    """

    def __init__(self, dt, time_scale=1.0, max_lag=0.02, window=2.0):
        if not (dt > 0 and time_scale > 0 and max_lag >= 0):
            raise ValueError(f"need dt > 0, time_scale > 0, max_lag >= 0; got {dt}, {time_scale}, {max_lag}")
        self.dt, self.scale, self.max_lag, self.window = float(dt), float(time_scale), float(max_lag), float(window)
        self.t0_wall = None      #: wall time [s] of sim time 0, moved forward by each slip
        self.started_wall = None  #: wall time [s] of :meth:`start`
        self.sim_t = 0.0         #: sim time of the last sample handed out [s]
        self.slips = 0           #: times the clock slipped
        self.slipped_wall = 0.0  #: wall time the sim clock stood still [s]
        self.late = 0            #: samples handed out more than one period after their due time
        self._marks = []         # (wall, sim) over the recent window

    def start(self, now):
        """Anchor sim time 0 at wall time ``now`` [s]."""
        self.t0_wall = self.started_wall = float(now)
        self._marks = [(self.t0_wall, 0.0)]

    def due(self, now, limit=None):
        """How many samples to step at wall time ``now``; the caller steps exactly these.

        ``limit`` caps the answer (lockstep hands out one sample per answer);
        the rest of a backlog stays due, up to ``max_lag``.
        """
        if self.t0_wall is None:
            self.start(now)
        backlog = (now - self.t0_wall) * self.scale - self.sim_t  # sim seconds behind
        if backlog > self.max_lag + self.dt:
            slip = backlog - self.max_lag  # sim seconds the clock will not catch up
            self.t0_wall += slip / self.scale
            self.slips += 1
            self.slipped_wall += slip / self.scale
            backlog = self.max_lag
        n = max(0, int(math.floor(backlog / self.dt + 1e-9)))
        if limit is not None:
            n = min(n, limit)
        if n:
            # a sample more than one period behind its due time leaves late
            self.late += sum(1 for k in range(n) if backlog - k * self.dt >= 2 * self.dt - 1e-9)
            self.sim_t += n * self.dt
            self._mark(now)
        return n

    def next_due(self):
        """Wall time [s] the next sample is due."""
        return self.t0_wall + (self.sim_t + self.dt) / self.scale

    def _mark(self, now):
        self._marks.append((now, self.sim_t))
        while len(self._marks) > 2 and now - self._marks[1][0] > self.window:
            self._marks.pop(0)

    @property
    def realtime_factor(self):
        """Sim seconds per wall second from :meth:`start` to the last sample (nan before)."""
        if len(self._marks) < 2:
            return math.nan
        wall = self._marks[-1][0] - self.started_wall
        return self.sim_t / wall if wall > 0 else math.nan

    @property
    def recent_factor(self):
        """Sim seconds per wall second over the last ``window`` wall seconds."""
        if len(self._marks) < 2:
            return math.nan
        (w0, s0), (w1, s1) = self._marks[0], self._marks[-1]
        return (s1 - s0) / (w1 - w0) if w1 > w0 else math.nan

    def describe(self):
        """One line: the factor, slips and late samples ("0 samples" before the first one, not nan)."""
        if not math.isfinite(self.realtime_factor):
            return "0 samples paced (no real-time factor)"
        return (f"ran at {self.realtime_factor:.2f}x real time ({self.sim_t:.2f} s of sim time; "
                f"clock slipped {self.slips} times, {self.slipped_wall:.2f} s in all; "
                f"{self.late} samples left late)")
