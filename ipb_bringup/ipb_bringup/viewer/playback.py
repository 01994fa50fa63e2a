"""Timing of a bag played into the viewer: play, pause, rate, seek (pure; the caller owns the clock).

A :class:`Playback` maps wall time to bag time, ``bag = origin + rate * (wall
- wall_origin)`` while playing, frozen while paused, clamped to the bag's
span; :meth:`Playback.advance` returns the index range of the messages (sorted
by stamp) whose stamps the bag time has passed since the last call.  A seek
backwards restarts the range there.
"""
import bisect

from ipb_msgs.errors import IpbError


class PlaybackError(IpbError, ValueError):
    """A bad rate, an empty bag or unsorted stamps."""


class Playback:
    """Play messages stamped ``stamps`` [s] (sorted) against a wall clock.

    Parameters
    ----------
    stamps : sequence of float
        Message times [s], non-decreasing.
    rate : float
        Bag seconds per wall second (> 0).
    """

    def __init__(self, stamps, rate=1.0):
        self.stamps = list(stamps)
        if not self.stamps:
            raise PlaybackError("nothing to play: the bag has none of the viewer's topics")
        if any(b < a for a, b in zip(self.stamps, self.stamps[1:])):
            raise PlaybackError("stamps must be sorted")
        self.start, self.end = self.stamps[0], self.stamps[-1]
        self._check_rate(rate)
        self.rate = float(rate)
        self.playing = False
        self._bag = self.start
        self._wall = None
        self._next = 0

    @staticmethod
    def _check_rate(rate):
        if not 0 < rate <= 100:
            raise PlaybackError(f"rate must be in (0, 100], got {rate}")

    def position(self, wall):
        """Bag time [s] at wall time ``wall`` [s]."""
        if not self.playing:
            return self._bag
        return min(self._bag + self.rate * (wall - self._wall), self.end)

    def _rebase(self, wall):
        self._bag, self._wall = self.position(wall), wall

    def play(self, wall):
        """Start (or go on) at wall time ``wall``; from the end, start over."""
        if self._bag >= self.end:
            self.seek(self.start, wall)
        self._rebase(wall)
        self.playing = True

    def pause(self, wall):
        self._rebase(wall)
        self.playing = False

    def set_rate(self, rate, wall):
        self._check_rate(rate)
        self._rebase(wall)
        self.rate = float(rate)

    def seek(self, bag_time, wall):
        """Jump to ``bag_time`` [s] (clamped to the bag); the next :meth:`advance` starts there."""
        self._bag, self._wall = min(max(bag_time, self.start), self.end), wall
        self._next = bisect.bisect_left(self.stamps, self._bag)
        if self._next == len(self.stamps):
            self._next -= 1

    @property
    def finished(self):
        return self._next >= len(self.stamps)

    def advance(self, wall):
        """``(first, stop)``: indices of the messages now due (``stamps[first:stop]``)."""
        now = self.position(wall)
        if self.playing and now >= self.end:
            self.playing, self._bag = False, self.end
        first = self._next
        self._next = bisect.bisect_right(self.stamps, now, lo=first)
        return first, self._next
