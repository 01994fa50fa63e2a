"""The controller's health for ``/diagnostics``, without ROS.

:class:`LoopHealth` counts, between two reports, the control cycles, the
loop overruns (a timer period that took more than ``overrun_factor`` periods
of wall time: the executor was late), the cycles with a stale input and the
safety trips; :meth:`report` turns them into a standard level (0 OK, 1 WARN,
2 ERROR, 3 STALE), a message and the values.  Overruns are counted, never
timed against a threshold in a test: on a busy machine they happen.
"""
from ipb_msgs.contract import ENVELOPE_REASONS

OK, WARN, ERROR, STALE = 0, 1, 2, 3
_TRIPS = set(ENVELOPE_REASONS) - {"ok", "saturated", "stale_state", "disarmed"}  # disarming is no trip


class LoopHealth:
    """Counters of one controller between reports.

    Parameters
    ----------
    period : float
        Control period [s].
    overrun_factor : float
        A cycle whose wall-clock interval exceeds ``overrun_factor * period`` is an overrun.
    """

    def __init__(self, period, overrun_factor=1.5):
        self.period = float(period)
        self.overrun_factor = float(overrun_factor)
        self.t_last = None
        self.total = {"cycles": 0, "overruns": 0, "stale_cycles": 0, "trips": 0}
        self.window = dict(self.total)
        self.reason = "stale_state"
        self.latched = None
        self.error = ""

    def cycle(self, wall_time, reason, latched, error=""):
        """One control cycle at ``wall_time`` [s, monotonic] that ended with ``reason``."""
        if self.t_last is not None and wall_time - self.t_last > self.overrun_factor * self.period:
            self._count("overruns")
        self.t_last = wall_time
        self._count("cycles")
        if reason == "stale_state":
            self._count("stale_cycles")
        if latched and latched != self.latched:
            self._count("trips")
        self.reason, self.latched, self.error = reason, latched, error

    def _count(self, key):
        self.total[key] += 1
        self.window[key] += 1

    def report(self, controller, law_values=None):
        """``(level, message, values)`` for the cycles since the last report; starts a new window.

        ``law_values`` (:meth:`ipb_control.plugin.Controller.diagnostics`) are added to the
        values; their ``"warning"``, if any, makes an otherwise OK report a WARN.
        """
        w, self.window = self.window, dict.fromkeys(self.window, 0)
        law_values = dict(law_values or {})
        warning = law_values.pop("warning", "")
        values = {"controller": controller, "reason": self.reason, "latched": self.latched or "",
                  **{f"{k}_window": v for k, v in w.items()}, **{f"{k}_total": v for k, v in self.total.items()},
                  **law_values}
        if self.error:
            values["error"] = self.error
        if w["cycles"] == 0:
            return STALE, "no control cycle since the last report", values
        if self.reason == "controller_error":
            return ERROR, f"law {controller} raised: {self.error}", values
        if self.latched or self.reason in _TRIPS:
            return ERROR, f"safety trip: {self.latched or self.reason} (call the reset service)", values
        if w["stale_cycles"]:
            return WARN, f"input stale in {w['stale_cycles']} of {w['cycles']} cycles", values
        if w["overruns"]:
            return WARN, f"{w['overruns']} loop overruns in {w['cycles']} cycles", values
        if warning:
            return WARN, warning, values
        return OK, f"{controller}: {self.reason}", values
