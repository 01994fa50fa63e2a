"""Voltage steps as the identification sees them: from a live session or from a recording.

A :class:`Step` is a run of samples at one applied voltage.  In a
recording the steps are found from the voltage itself: runs of a constant
non-zero voltage at least ``min_s`` long.  A step during which the
pendulum swings more than ``max_swing`` from hanging is discarded (the
rig's pendulum model, the fit's scale reference, is least trustworthy at
large angles; the report lists them).
"""
import math
from dataclasses import dataclass

import numpy as np

from .errors import IdentifyError


@dataclass
class Step:
    """Samples ``x`` [m], ``theta`` [rad], applied ``u`` [V] at interval ``dt`` [s] of one step."""

    x: np.ndarray
    theta: np.ndarray
    u: np.ndarray
    dt: float
    volts: float
    t0: float = 0.0     #: start in the recording [s]
    cut: bool = False   #: stopped early (soft limit)

    @property
    def duration(self):
        return self.x.size * self.dt

    def swing(self):
        """Largest |theta| from hanging [rad] (nearest multiple of a turn)."""
        th = self.theta - 2 * math.pi * np.round(np.median(self.theta) / (2 * math.pi))
        return float(np.max(np.abs(th)))


def from_arrays(t, x, theta, u, min_s=0.3, tol=0.02, max_s=2.0):
    """Steps found in uniform samples: runs of constant non-zero ``u`` at least ``min_s`` long.

    A longer run keeps its first ``max_s`` seconds (a slow search for a switch is a step too).
    """
    t, x, theta, u = (np.asarray(a, dtype=float) for a in (t, x, theta, u))
    if t.size < 20:
        raise IdentifyError("the recording has fewer than 20 samples")
    dt = float(np.median(np.diff(t)))
    change = np.nonzero(np.abs(np.diff(u)) > tol)[0] + 1
    starts = np.concatenate([[0], change])
    ends = np.concatenate([change, [u.size]])
    out = []
    for a, b in zip(starts, ends):
        if (b - a) * dt >= min_s and abs(u[a]) > tol:
            b = min(b, a + int(round(max_s / dt)))
            out.append(Step(x[a:b], theta[a:b], u[a:b], dt, float(np.median(u[a:b])), float(t[a] - t[0])))
    return out


def from_session(session, plan):
    """The played steps of ``plan`` (``experiment.play``) with the voltage the driver applied."""
    t, x, theta, _ = session.positions()
    u = session.applied_volts()
    dt = float(np.median(np.diff(t)))
    out = []
    for rec in plan.steps:
        a, b = rec.i0 + 1, rec.i1  # the first sample still holds the previous command
        if b - a < 20:
            continue
        out.append(Step(x[a:b], theta[a:b], u[a:b], dt, rec.volts, float(t[a]), rec.cut))
    return out


def split_swinging(steps, max_swing):
    """``(kept, discarded)``: steps whose pendulum stayed within ``max_swing`` [rad] and the others."""
    kept = [s for s in steps if s.swing() <= max_swing]
    return kept, [s for s in steps if s.swing() > max_swing]


def what_is_missing(steps, tau_guess):
    """Sentences naming what these steps cannot determine and what to record (empty: enough)."""
    out = []
    if not steps:
        return ["no voltage steps at all (runs of a constant non-zero voltage >= 0.3 s): nothing can be "
                "determined; record `ipb identify motor --port DEV` or steps at several voltages both ways"]
    long_enough = [s for s in steps if s.duration >= 3 * tau_guess]
    if not long_enough:
        out.append(f"no step lasts 3 time constants ({3 * tau_guess:.2f} s): the steady speed, hence the "
                   "damping (Kt Kb/Ra + Dm)/r^2, cannot be determined; hold each step longer")
    for sign, word in ((1, "positive"), (-1, "negative")):
        levels = {round(abs(s.volts), 1) for s in steps if s.volts * sign > 0}
        if len(levels) < 2:
            out.append(f"fewer than two {word} voltage levels: the dead band and the force per volt cannot be "
                       f"told apart that way; record steps at two or more {word} voltages")
    return out
