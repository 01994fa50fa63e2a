"""Pivot-encoder counts lost when the cart reverses (the thesis's section 5.3.1 fault).

The thesis bench's pendulum angle drifted while the cart moved: stray counts
appeared "immediately after the moving cart changed its direction" (thesis
section 5.3.1, fig. 5.9), up to 15 degrees in 5 minutes after the
optocoupler fix.  The true pendulum is unaffected; only its *measurement*
jumps.  Fittable model (a step function of known shape):

    theta_meas(t) = theta(t) + (offset / events) * min(n(t), events)

with ``n(t)`` the number of cart reversals up to time ``t`` (see
:func:`cart_reversal_times`) and ``events`` (a whole number) the number of
reversals that slipped, taken as the first ``events`` reversals of the
recording; ``offset`` [rad] is the total slip after all of them.  For a given
``events`` the measurement is linear in ``offset``, so ``offset`` comes from
linear least squares; a caller that assumes every reversal slips sets
``events`` to ``len(cart_reversal_times(t, x))``.  ``events = 0`` means no
slip.  If the recording has fewer reversals than ``events``, only those
happen (the total then stays below ``offset``).
"""
import numpy as np

from ..terms import Term
from ._checks import require_whole

#: Travel [m] the cart must go back from an extremum before it counts as a
#: reversal (rejects sub-millimetre jitter and encoder noise; 1 mm is about
#: 260 cart counts on the thesis bench).
REVERSAL_HYSTERESIS = 1e-3


def cart_reversal_times(t, x, hysteresis=REVERSAL_HYSTERESIS):
    """Times [s] at which the cart position ``x`` [m] turns around.

    A reversal is an extremum of ``x`` followed by travel of at least
    ``hysteresis`` [m] the other way; its time is the extremum's sample time.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    times = []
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
            times.append(t[ext])
            direction = -direction
            ext = k
    return np.array(times)


class PendulumEncoderSlip(Term):
    """Measured angle steps by ``offset / events`` [rad] at each of the first ``events`` cart reversals."""

    name = "pendulum_encoder_slip"
    param_names = ("events", "offset")
    units = {"events": "count", "offset": "rad"}
    has_force = False

    def __init__(self, **params):
        super().__init__(**params)
        require_whole(self, "events")

    def slip(self, t, x):
        """Angle added to the measurement [rad] at times ``t`` for cart positions ``x`` [m]."""
        events = int(self.params["events"])
        t = np.asarray(t, dtype=float)
        if events == 0:
            return np.zeros_like(t)
        reversals = cart_reversal_times(t, x)[:events]
        count = np.searchsorted(reversals, t, side="right")
        return self.params["offset"] / events * count

    def transform_measurement(self, t, q):
        q = np.array(q, dtype=float)
        q[:, 1] += self.slip(t, q[:, 0])
        return q
