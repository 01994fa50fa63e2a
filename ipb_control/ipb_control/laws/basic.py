"""The two laws that ignore the state: ``zero`` and the open-loop ``profile``.

``profile`` plays a voltage signal for system identification (excitation):
time runs from the moment the law takes over (:meth:`Controller.start`).
"""
import math

from ..plugin import Controller, ControllerError

PROFILE_KINDS = ("step", "steps", "sine", "square", "chirp")


class ZeroController(Controller):
    """Always 0 V (the motor terminals shorted by the driver: dynamic braking)."""

    name = "zero"

    def update(self, t, state):
        return 0.0


class ProfileController(Controller):
    """Open-loop voltage profile.

    Parameters (``params``)
    -----------------------
    kind : str
        ``step`` (``amplitude`` after ``delay``), ``steps`` (``levels`` [V],
        each held ``hold`` [s]), ``sine`` / ``square`` (``amplitude`` [V] at
        ``frequency`` [Hz]), ``chirp`` (linear sweep ``f0`` -> ``f1`` [Hz]
        over ``duration``).
    offset : float
        Added to the signal [V].
    delay : float
        Time [s] at ``offset`` before the signal starts.
    duration : float
        Signal length [s] after ``delay``; 0 V afterwards (``0`` = forever,
        not allowed for ``chirp``).
    """

    name = "profile"
    defaults = {"kind": "step", "amplitude": 1.0, "offset": 0.0, "delay": 0.0,
                "duration": 0.0, "frequency": 1.0, "f0": 0.1, "f1": 10.0,
                "levels": [1.0, -1.0], "hold": 1.0}
    descriptions = {"kind": "step, steps, sine, square or chirp", "amplitude": "signal amplitude [V]",
                    "offset": "added to the signal [V]", "delay": "time at offset before the signal [s]",
                    "duration": "signal length after delay [s] (0 = forever)",
                    "frequency": "sine/square frequency [Hz]", "f0": "chirp start frequency [Hz]",
                    "f1": "chirp end frequency [Hz]", "levels": "steps: the voltages [V]",
                    "hold": "steps: time each level is held [s]"}
    ranges = {"delay": (0.0, 1e6), "duration": (0.0, 1e6), "hold": (0.0, 1e6)}

    def reset(self, rig, params):
        super().reset(rig, params)
        p = self.params
        if p["kind"] not in PROFILE_KINDS:
            raise ControllerError(f"profile: kind must be one of {', '.join(PROFILE_KINDS)}, "
                                  f"got {p['kind']!r}")
        for key in ("amplitude", "offset", "delay", "duration", "frequency", "f0", "f1", "hold"):
            value = p[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ControllerError(f"profile: {key} must be a finite number, got {value!r}")
        for key in ("delay", "duration"):
            if p[key] < 0:
                raise ControllerError(f"profile: {key} must not be negative")
        if p["kind"] == "chirp" and p["duration"] <= 0:
            raise ControllerError("profile: chirp needs duration > 0")
        if p["kind"] == "steps":
            levels = p["levels"]
            if not isinstance(levels, (list, tuple)) or not levels or not all(
                    isinstance(v, (int, float)) and math.isfinite(v) for v in levels):
                raise ControllerError("profile: levels must be a non-empty list of volts")
            if p["hold"] <= 0:
                raise ControllerError("profile: hold must be positive")
        self._t0 = None

    def start(self, t, state, u_previous):
        self._t0 = t

    def signal(self, tau):
        """Profile value [V] at ``tau`` [s] after the law took over."""
        p = self.params
        tau = tau - p["delay"]
        if tau < 0:
            return p["offset"]
        if p["duration"] > 0 and tau >= p["duration"]:
            return 0.0
        kind, a = p["kind"], p["amplitude"]
        if kind == "step":
            value = a
        elif kind == "steps":
            value = p["levels"][int(tau // p["hold"]) % len(p["levels"])]
        elif kind == "sine":
            value = a * math.sin(2 * math.pi * p["frequency"] * tau)
        elif kind == "square":
            value = a if math.sin(2 * math.pi * p["frequency"] * tau) >= 0 else -a
        else:  # chirp: phase is the integral of the linearly swept frequency
            rate = (p["f1"] - p["f0"]) / p["duration"]
            value = a * math.sin(2 * math.pi * (p["f0"] * tau + 0.5 * rate * tau * tau))
        return p["offset"] + value

    def update(self, t, state):
        if self._t0 is None:
            self._t0 = t
        return self.signal(t - self._t0)
