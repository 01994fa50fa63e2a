"""One candidate's failure never ends a diagnosis: a failed trial is reported and skipped.

A fit can fail on physics outside the catalogue: an effect's parameters leave
the range its term accepts (``input_delay.delay must not be negative``), the
linear algebra meets a singular system, or the simulation diverges.  Every
trial of the search (a single effect, a greedy step, a pair, a head-to-head, a
backward step, the term search) runs through :func:`attempt`, which turns such
a failure into ``None`` plus a record ``{"trial", "reason"}`` for the JSON
(``fit.failed_trials``) and a progress line; the caller goes on as if the trial
had not helped.  Interrupts and programming errors (``TypeError``,
``KeyError``, ...) are not caught.
"""
import math

import numpy as np

from ipb_msgs.errors import IpbError

#: What a fit on awkward data may raise (ipb's bad-value errors are ValueErrors too).
FIT_FAILURES = (IpbError, ValueError, ArithmeticError, np.linalg.LinAlgError)


class FitDiverged(IpbError, ValueError):
    """A fit returned a non-finite cost (its simulation blew up)."""


def reason(exc):
    """The first line of ``exc``'s message (its type when it has none)."""
    lines = str(exc).strip().splitlines()
    return lines[0] if lines else type(exc).__name__


def finite(score):
    """``score``, or :class:`FitDiverged` when its fit-part cost is not finite (no cost: passes)."""
    cost = getattr(score, "train_cost", 0.0)
    if not math.isfinite(cost):
        raise FitDiverged(f"the fit diverged (fit-part cost {cost})")
    return score


def attempt(what, fn, failed, say=None):
    """``fn()``, or ``None`` when it raises one of :data:`FIT_FAILURES`.

    Parameters
    ----------
    what : str
        The trial in words ("input_delay alone", "pair a + b").
    fn : callable()
    failed : list
        Receives ``{"trial": what, "reason": text}`` on failure.
    say : callable(str), optional
    """
    try:
        return fn()
    except FIT_FAILURES as exc:
        failed.append({"trial": what, "reason": reason(exc)})
        if say:
            say(f"  skipped {what}: {reason(exc)}")
        return None
