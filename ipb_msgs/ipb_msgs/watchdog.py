"""A watchdog timer of a :class:`ipb_msgs.fast_loop.FastLoop`, fed by each message it guards."""
from . import deadline as _deadline


class Watchdog:
    """``callback()`` ``first`` s after the last :meth:`feed`, then every ``period`` s until fed again.

    With ``kernel`` (the default), on the steady clock a kernel timer (:class:`ipb_msgs.deadline.Deadline`, its
    own thread at the loop's priority) that :meth:`feed` re-arms without waking
    any thread; on simulated time (``use_sim_time``) a ROS timer of the loop
    that follows ``/clock`` and that :meth:`feed` resets (each reset wakes the
    loop once), as also with ``kernel=False``.  Armed from creation.  The callback runs under the loop's lock.
    """

    def __init__(self, loop, first, period, callback, kernel=True):
        self.loop = loop
        self.first_ns, self.period_ns = int(round(first * 1e9)), int(round(period * 1e9))
        self.callback = callback
        self._deadline = self._timer = None
        self._watching = True
        if kernel and not _uses_sim_time(loop.node) and _deadline.available():
            self._deadline = _deadline.Deadline(self._fire_locked, name=loop.name[:11] + "-wdog",
                                                priority=loop.realtime_priority)
            self._deadline.arm(self.first_ns, self.period_ns)
        else:
            self._timer = loop.timer(first, self._fire)

    @property
    def steady(self):
        """True when a kernel timer (not a ROS timer) serves this watchdog."""
        return self._deadline is not None

    def feed(self):
        """Postpone the next call to ``first`` s from now (then every ``period`` s)."""
        if self._deadline is not None:
            self._deadline.arm(self.first_ns, self.period_ns)
            return
        if not self._watching:
            self._watching = True
            self._timer.timer_period_ns = self.first_ns
        self._timer.reset()

    def _fire(self):  # the loop thread, under the lock (ROS timer)
        if self._watching:  # after the first tick: one per period
            self._watching = False
            self._timer.timer_period_ns = self.period_ns
            self._timer.reset()
        self.callback()

    def _fire_locked(self):  # the Deadline's thread
        with self.loop.lock:
            self.callback()

    def close(self):
        if self._deadline is not None:
            self._deadline.close()


def _uses_sim_time(node):
    try:
        return bool(node.get_parameter("use_sim_time").value)
    except Exception:  # noqa: BLE001 - a node without the parameter runs on its own clock
        return False
