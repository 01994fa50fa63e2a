"""Pivot-encoder counts lost when the cart reverses (the thesis's section 5.3.1 fault).

The thesis bench's pendulum angle drifted while the cart moved: stray counts
appeared "immediately after the moving cart changed its direction" (thesis
section 5.3.1, fig. 5.9), up to 15 degrees in 5 minutes after the
optocoupler fix.  The true pendulum is unaffected; only its *measurement*
jumps.  Two fittable forms, which add:

* **as it happens** (what the diagnoser fits): up to ``MAX_EVENTS`` slip
  events, event ``k`` a jump of ``size_k`` [rad] of the measured angle at
  time ``time_k`` [s] (on the recording's own clock, so it may be negative), kept for the rest
  of the recording; an event with ``size_k = 0`` does not happen (the
  parameters are sparse: unnamed slots are 0).  Sizes are free and of
  either sign, as the thesis's stray counts are;

      theta_meas(t) = theta(t) + sum_k size_k H(t - time_k)

  (``H(s) = 1`` for ``s >= 0``).  The measurement is linear in the sizes;
* **uniform** (a simple generator): the first ``events`` cart reversals
  (:func:`cart_reversal_times`) each slip by ``offset / events``,

      theta_meas(t) += (offset / events) * min(n(t), events)

  with ``n(t)`` the number of reversals up to ``t``; ``events = 0`` means no
  uniform slip.

A rig file names only the parameters it needs, e.g.
``{name: pendulum_encoder_slip, time_1: 3.52, size_1: 0.00126}``.
"""
import numpy as np

from ..integrator import jit_decorator
from ..terms import Term, TermError
from ._checks import require_whole

#: Travel [m] the cart must go back from an extremum before it counts as a
#: reversal (rejects sub-millimetre jitter and encoder noise; 1 mm is about
#: 260 cart counts on the thesis bench).
REVERSAL_HYSTERESIS = 1e-3
#: Slip events one term can hold (a 40 s recording of voltage steps has ~20 reversals).
MAX_EVENTS = 24
#: Parameter names of the events, ``time_1, size_1, ...``.
EVENT_PARAMS = tuple(p for k in range(1, MAX_EVENTS + 1) for p in (f"time_{k}", f"size_{k}"))


def _reversal_indices(x, hysteresis):
    """Sample indices of the extrema that are reversals (see :func:`cart_reversal_times`)."""
    out = np.empty(x.size, dtype=np.int64)
    count = 0
    direction = 0  # +1 moving to +x, -1 to -x, 0 not yet moved by the hysteresis
    ext = 0        # index of the running extremum in the current direction
    for k in range(1, x.size):
        if direction == 0:
            if abs(x[k] - x[0]) >= hysteresis:
                direction = 1 if x[k] > x[0] else -1
                ext = k
        elif direction * (x[k] - x[ext]) > 0:
            ext = k
        elif direction * (x[ext] - x[k]) >= hysteresis:
            out[count] = ext
            count += 1
            direction = -direction
            ext = k
    return out[:count]


# Compiled: the uniform slip form runs it on every simulated trajectory of a fit.
_reversal_indices = jit_decorator(cache=True)(_reversal_indices)


def cart_reversal_times(t, x, hysteresis=REVERSAL_HYSTERESIS):
    """Times [s] at which the cart position ``x`` [m] turns around.

    A reversal is an extremum of ``x`` followed by travel of at least
    ``hysteresis`` [m] the other way; its time is the extremum's sample time.
    """
    t = np.asarray(t, dtype=float)
    x = np.ascontiguousarray(x, dtype=float)
    return t[_reversal_indices(x, float(hysteresis))]


def event_params(times, sizes):
    """Parameters ``{time_k: .., size_k: ..}`` of slip events (at most ``MAX_EVENTS``)."""
    times, sizes = np.atleast_1d(times), np.atleast_1d(sizes)
    if times.size != sizes.size or times.size > MAX_EVENTS:
        raise TermError(f"pendulum_encoder_slip: {times.size} times, {sizes.size} sizes "
                        f"(at most {MAX_EVENTS} events)")
    out = {}
    for k, (tk, sk) in enumerate(zip(times, sizes), 1):
        out[f"time_{k}"], out[f"size_{k}"] = float(tk), float(sk)
    return out


class PendulumEncoderSlip(Term):
    """Measured-angle jumps: ``size_k`` [rad] at ``time_k`` [s], plus ``offset / events`` at each of
    the first ``events`` cart reversals."""

    name = "pendulum_encoder_slip"
    param_names = ("events", "offset") + EVENT_PARAMS
    units = {"events": "count", "offset": "rad",
             **{p: ("s" if p.startswith("time") else "rad") for p in EVENT_PARAMS}}
    has_force = False

    def __init__(self, **params):
        # Unnamed parameters are 0: no uniform slip, no event in that slot.
        super().__init__(**{k: params.get(k, 0.0) for k in self.param_names},
                         **{k: v for k, v in params.items() if k not in self.param_names})
        require_whole(self, "events")

    def events(self):
        """``(times, sizes)`` of the events that happen (non-zero size), in time order."""
        pairs = [(self.params[f"time_{k}"], self.params[f"size_{k}"]) for k in range(1, MAX_EVENTS + 1)
                 if self.params[f"size_{k}"] != 0.0]
        pairs.sort()
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])

    def to_dict(self):
        """Rig-file form with the parameters that are not 0 only (0 is every slot's default)."""
        out = {"name": self.name}
        out.update({k: v for k, v in self.params.items() if v != 0.0})
        return out

    def slip(self, t, x):
        """Angle added to the measurement [rad] at times ``t`` for cart positions ``x`` [m]."""
        t = np.asarray(t, dtype=float)
        out = np.zeros_like(t)
        events = int(self.params["events"])
        if events:
            reversals = cart_reversal_times(t, x)[:events]
            out += self.params["offset"] / events * np.searchsorted(reversals, t, side="right")
        times, sizes = self.events()
        if times.size:
            steps = np.concatenate([[0.0], np.cumsum(sizes)])
            out += steps[np.searchsorted(times, t, side="right")]
        return out

    def transform_measurement(self, t, q):
        q = np.array(q, dtype=float)
        q[:, 1] += self.slip(t, q[:, 0])
        return q
