"""Transport delay between the commanded and the applied input.

Serial links, driver PWM filters and the controller's own loop delay the
voltage the motor sees: ``u_applied(t) = u_cmd(t - d)`` (d = ``delay`` [s]).
The plant holds each input sample on ``[t_k, t_{k+1})`` (zero-order hold),
so the delayed hold signal generally does not fall on the sample grid.  We
give interval ``k`` the exact *mean* of the delayed hold signal over it,

    u_k' = (U(t_{k+1} - d) - U(t_k - d)) / (t_{k+1} - t_k),   U(s) = int u_zoh,

which is an exact shift when ``d`` is a whole number of samples and varies
continuously with ``d`` in between (so ``d`` can be fitted).  Before the first
sample the input is taken to be the first sample's value.  It acts in
:meth:`ipb_sim.plant.Plant.simulate`; a caller stepping the plant sample by
sample must apply :meth:`InputDelay.transform_input` to its input history.
"""
import numpy as np

from ..terms import Term, TermError
from ._checks import require_nonnegative


def _zoh_integral(t, u, s):
    """``int_{t[0]}^{s} u_zoh`` for query times ``s`` (held first/last value outside)."""
    steps = np.diff(t) * u[:-1]
    knots = np.concatenate([[0.0], np.cumsum(steps)])
    k = np.clip(np.searchsorted(t, s, side="right") - 1, 0, t.size - 1)
    return knots[k] + (s - t[k]) * u[k]


class InputDelay(Term):
    """Delay of ``delay`` [s] on the input (mean of the delayed zero-order hold per interval)."""

    name = "input_delay"
    param_names = ("delay",)
    units = {"delay": "s"}
    has_force = False

    def __init__(self, **params):
        super().__init__(**params)
        require_nonnegative(self, "delay")

    def transform_input(self, t, u):
        t = np.asarray(t, dtype=float)
        u = np.broadcast_to(np.asarray(u, dtype=float), t.shape)
        d = self.params["delay"]
        if d == 0.0 or t.size < 2:
            return u.copy()
        if np.any(np.diff(t) <= 0):
            raise TermError("input_delay: times must be strictly increasing")
        big_u = _zoh_integral(t, u, t - d)
        out = np.empty_like(u)
        out[:-1] = np.diff(big_u) / np.diff(t)
        # The last sample has no interval of its own: the delayed signal at its time.
        k = np.clip(np.searchsorted(t, t[-1] - d, side="right") - 1, 0, t.size - 1)
        out[-1] = u[k]
        return out
