"""Exogenous input of a closed-loop run: cart set-point steps and a voltage dither.

What a student adds to a balancing run so that it excites the plant: the
cart set point steps through ``levels`` [m], each held ``hold`` [s], and a
pseudo-random binary dither of ``+-dither`` [V], each level held
``dither_hold`` [s], is added to the law's output (before the safety
envelope).  The law sees the cart relative to the set point
(``x - x_ref``), so any law that holds the cart at 0 follows it.

Both are deterministic functions of ``tau = t - t0``, with ``t`` the stamp
of the newest JointState (the sample clock, which a recording keeps) and
``t0`` the stamp of the first state after the excitation was configured.
:meth:`Excitation.to_dict` (recorded on ``/ipb/control/status``) is therefore
all a replay needs to regenerate the input sample by sample.  Times are
rounded to whole microseconds before they are divided into holds, so a stamp
that sits on a step boundary falls on the same side in the run and in its
replay.

The dither's level ``k`` is the sign of a 64-bit integer hash
(SplitMix64, Steele, Lea & Flood, "Fast splittable pseudorandom number
generators", OOPSLA 2014) of ``(seed, k)``: no generator state to carry.
"""
import math
from dataclasses import dataclass, field

from .plugin import ControllerError

_MASK = (1 << 64) - 1


class ExcitationError(ControllerError):
    """Bad excitation parameters."""


def splitmix64(z):
    """SplitMix64 finaliser of the integer ``z`` (a well-mixed 64-bit integer)."""
    z = (z + 0x9E3779B97F4A7C15) & _MASK
    z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & _MASK
    z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & _MASK
    return z ^ (z >> 31)


def _number(name, value, positive=False):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ExcitationError(f"excitation: {name} must be a finite number, got {value!r}")
    if positive and value <= 0:
        raise ExcitationError(f"excitation: {name} must be positive, got {value!r}")
    return float(value)


def _micro(seconds):
    return int(round(seconds * 1e6))


@dataclass
class Excitation:
    """Set-point steps and dither (see the module docstring).

    Parameters
    ----------
    levels : list of float
        Cart set points [m], cycled; empty = set point 0.
    hold : float
        Time each set point is held [s].
    dither : float
        Dither amplitude [V]; 0 = none.
    dither_hold : float
        Time each dither level is held [s].
    seed : int
        Selects the dither sequence.
    t0 : float or None
        Sample-clock stamp [s] where ``tau = 0``; None until the first state.
    """

    levels: list = field(default_factory=list)
    hold: float = 3.0
    dither: float = 0.0
    dither_hold: float = 0.02
    seed: int = 0
    t0: float = None

    def __post_init__(self):
        try:  # ROS gives a double array as array.array
            if isinstance(self.levels, (str, bytes)):
                raise TypeError
            levels = list(self.levels)
        except TypeError:
            raise ExcitationError(f"excitation: levels must be a list of metres, got {self.levels!r}") from None
        self.levels = [_number("levels", v) for v in levels]
        self.hold = _number("hold", self.hold, positive=True)
        self.dither = _number("dither", self.dither)
        if self.dither < 0:
            raise ExcitationError("excitation: dither must not be negative")
        self.dither_hold = _number("dither_hold", self.dither_hold, positive=True)
        if isinstance(self.seed, bool) or not isinstance(self.seed, int):
            raise ExcitationError(f"excitation: seed must be an integer, got {self.seed!r}")
        if self.t0 is not None:
            self.t0 = _number("t0", self.t0)

    @property
    def active(self):
        """True when it changes anything (set points other than 0, or a dither)."""
        return any(v != 0.0 for v in self.levels) or self.dither > 0

    def start(self, t):
        """Set ``t0`` [s] if not set yet (the first state's stamp)."""
        if self.t0 is None:
            self.t0 = float(t)

    def _index(self, t, hold):
        return (_micro(t) - _micro(self.t0)) // _micro(hold)

    def reference(self, t):
        """Cart set point [m] at stamp ``t`` [s] (0 before ``t0`` and with no levels)."""
        if not self.levels or self.t0 is None or t < self.t0:
            return 0.0
        return self.levels[self._index(t, self.hold) % len(self.levels)]

    def dither_at(self, t):
        """Dither voltage [V] at stamp ``t`` [s]."""
        if self.dither == 0.0 or self.t0 is None or t < self.t0:
            return 0.0
        k = self._index(t, self.dither_hold)
        h = splitmix64(((self.seed & 0xFFFFFFFF) << 32) ^ (k & 0xFFFFFFFF))
        return self.dither if h >> 63 else -self.dither

    def to_dict(self):
        """JSON-able form (what the controller node records)."""
        return {"levels": list(self.levels), "hold": self.hold, "dither": self.dither,
                "dither_hold": self.dither_hold, "seed": self.seed, "t0": self.t0}

    @classmethod
    def from_dict(cls, data):
        """Inverse of :meth:`to_dict`; unknown keys raise :class:`ExcitationError`."""
        data = dict(data or {})
        known = {"levels", "hold", "dither", "dither_hold", "seed", "t0"}
        unknown = sorted(set(data) - known)
        if unknown:
            raise ExcitationError(f"excitation: unknown parameter {unknown[0]!r} "
                                  f"(known: {', '.join(sorted(known))})")
        return cls(**data)
