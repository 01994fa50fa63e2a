"""Candidates of a long recording tried on a stretch first; only those with support there see all data.

Every candidate fit simulates the whole fit part once per Jacobian column, so the
catalogue search costs time in proportion to the recording's length, and on a
recording without a hidden effect it is nearly all of the diagnosis
(``benchmarks/diagnose_profile.py``: 85 % of a 160 s balancing run's CPU).  When the
fit part is longer than :data:`LONG_FIT_S`, :func:`prescreen` first runs the
whole catalogue search (single fits, pairs, later rounds) on a stretch of
:data:`STRETCH_S` seconds of the fit part, cut like a recording of its own (its
first 70 % fitted, the rest held out), starting from the nominal refit of all
data.  Only the effects that show some support there go on to the search on all
data:

* every effect of the stretch's findings;
* every single candidate, pair, or effect tried on top of the stretch's findings
  (the greedy rounds) that meets either half of the finding bar there:
  its held-out error fell by at least :data:`PROMISING_HELDOUT` (half of
  :data:`.verdict.MIN_HELDOUT`: the held-out gain is a ratio, expected the same on
  the stretch as on all data, but noisier), or the fit part's information
  criterion prefers it (``delta_bic >=`` :data:`.verdict.MIN_BIC`: a slow effect,
  pivot dry friction on a decaying free swing, showed ΔBIC 146 on a stretch whose
  held-out part, late in the swing, it predicted 2 % worse);
* every effect the stretch could not judge (not applicable there, or its fit
  failed).

The stretch's search only screens (``search(screen=True)``: its findings are
neither polished nor revisited); the decisions are made on all data.  The
others are reported as skipped, with their evidence on the stretch.  The
stretch is the one with the largest weighted nominal-refit residual, where
missing physics shows most; an effect that shows only outside it is judged by
what the stretch shows (the price of a search whose cost does not grow with the
recording).  Recordings whose fit part is at most :data:`LONG_FIT_S` long are
searched as before.
"""
import dataclasses

import numpy as np

from . import verdict
from .candidates import Engine
from .numbers import heldout_evidence
from .search import applicability, search

#: A fit part longer than this [s] has its candidates tried on a stretch first.  The
#: suites' recordings (20-60 s) stay below it, so they are searched on all data.
LONG_FIT_S = 60.0
#: Length [s] of the stretch: a 40 s recording's worth (28 s fitted, 12 s held out).
STRETCH_S = 40.0
#: Held-out gain on the stretch that sends a candidate on to all data.
PROMISING_HELDOUT = verdict.MIN_HELDOUT / 2


@dataclasses.dataclass
class Prescreen:
    """What :func:`prescreen` decided.

    Attributes
    ----------
    start, end : float
        The stretch [s from the recording's start, as the text output's times].
    kept : dict
        Effect -> why it goes on to the search on all data.
    skipped : dict
        Effect -> why not (its evidence on the stretch).  An effect in neither is one the
        recording cannot reveal at all (:func:`.search.applicability`).
    result : SearchResult
        The stretch's own search.
    """

    start: float
    end: float
    kept: dict
    skipped: dict
    result: object

    def to_json(self):
        return {"start": self.start, "end": self.end, "kept": dict(self.kept), "skipped": dict(self.skipped),
                "findings": [c.name for c in self.result.findings]}


def _supported(ev):
    """Whether evidence ``ev`` (a candidate's, or a pair trial's) meets either half of the bar (module docstring)."""
    gain, bic = ev["heldout_improvement"], ev["delta_bic"]
    return bool((np.isfinite(gain) and gain >= PROMISING_HELDOUT) or (np.isfinite(bic) and bic >= verdict.MIN_BIC))


def window(residual, weights, signals, dt, length_s):
    """Samples ``(i0, i1)`` of the ``length_s`` run of ``residual`` with the largest weighted square sum.

    Parameters
    ----------
    residual : array (n, 2)
        A fit's residual [m, rad].
    weights : array (2,)
        ``1 / sigma`` per signal [1/m, 1/rad].
    signals : sequence of int
        The measured signals (0 = x, 1 = theta).
    dt : float
        Sample interval [s].
    length_s : float
        Length of the run [s].

    Returns
    -------
    tuple of int
        ``i0 <= i < i1``; the whole residual when it is not longer than ``length_s``.
    """
    n = residual.shape[0]
    count = int(round(length_s / dt))
    if count >= n:
        return 0, n
    ss = np.zeros(n)
    for s in signals:
        ss += (residual[:, s] * weights[s]) ** 2
    cum = np.concatenate([[0.0], np.cumsum(ss)])
    i0 = int(np.argmax(cum[count:] - cum[:-count]))
    return i0, i0 + count


def stretch_engine(engine, nominal, i0, i1, say=None):
    """An :class:`.candidates.Engine` on samples ``i0 .. i1 - 1`` and its nominal fit there.

    The stretch keeps the whole recording's weights, held parameters, segment length and
    models; its nominal parameters are refitted on it from the nominal refit of all data,
    so its candidates are judged against what the nominal model does on the same samples.
    """
    rec = engine.rec.slice(i0, i1, f" [stretch {engine.rec.t[i0] - engine.rec.t[0]:.0f} s]")
    sub = Engine(engine.rig, rec, engine.tried, engine.noise_rms, engine.cut / engine.rec.t.size,
                 progress=say, model_specs=engine.specs)
    sub._models, sub.weights, sub.held = engine._models, engine.weights, dict(engine.held)
    sub._segment_s = engine.segment_s()
    start = dataclasses.replace(nominal, states=sub.problem(nominal.model).initial_states(nominal.values))
    return sub, sub.fit((), start)


def sent_on(found, names, t0, t1):
    """``(kept, skipped)``: which of the effects ``names`` the stretch's search ``found`` sends on, and why.

    Parameters
    ----------
    found : SearchResult
        The stretch's search (``search(screen=True)``).
    names : sequence of str
        The effects it was given.
    t0, t1 : float
        The stretch [s from the recording's start], for the words.

    Returns
    -------
    kept, skipped : dict
        Effect -> why (module docstring); every name is in one of them.
    """
    kept, skipped = {}, {}
    for c in found.findings:
        kept[c.name] = "a finding on the stretch"
    for t in found.on_top:  # a 3 ms delay beside cart dry friction shows only on top of the friction
        if _supported(t):
            kept.setdefault(t["effect"], f"on top of {', '.join(t['on'])} on the stretch: held-out error "
                                         f"{-100 * t['heldout_improvement']:+.1f} %, dBIC {t['delta_bic']:.0f}")
    for pair in found.ties:
        for name in pair:
            kept.setdefault(name, f"indistinguishable on the stretch from {' and '.join(n for n in pair if n != name)}")
    for p in found.pairs:
        if _supported(p):
            for name in p["effects"]:
                kept.setdefault(name, f"in a pair on the stretch: held-out error "
                                      f"{-100 * p['heldout_improvement']:+.1f} %, dBIC {p['delta_bic']:.0f}")
    for name, why in found.skipped.items():
        kept.setdefault(name, f"not judged on the stretch ({why})")
    for c in found.scored:
        if c.name in kept:
            continue
        if _supported(c.evidence):
            kept[c.name] = f"{heldout_evidence(c.evidence)} on the stretch"
        else:
            skipped[c.name] = (f"decided on the stretch {t0:.1f} .. {t1:.1f} s: {heldout_evidence(c.evidence)} "
                               f"there (a held-out gain of {100 * PROMISING_HELDOUT:.0f} % or a dBIC of "
                               f"{verdict.MIN_BIC:.0f} sends it on to all data)")
    for name in names:
        if name not in kept and name not in skipped:
            kept[name] = "not tried on the stretch"
    return kept, skipped


def prescreen(engine, nominal, specs, say, max_findings=3):
    """The stretch's search and what it sends on (module docstring), or ``None`` for a short fit part.

    Returns
    -------
    Prescreen or None
    """
    if engine.train.duration <= LONG_FIT_S:
        return None
    # What all data cannot reveal is not tried on the stretch: the search on all data reports it.
    names, _ = applicability(engine, nominal.model, specs)
    if not names:
        return None
    i0, i1 = window(nominal.train_residual, engine.weights, nominal.model.signals(), engine.rec.dt, STRETCH_S)
    t0 = float(engine.rec.t[i0] - engine.rec.t[0])
    t1 = float(engine.rec.t[i1 - 1] - engine.rec.t[0])
    say(f"long recording: every candidate first tried on the stretch {t0:.1f} .. {t1:.1f} s "
        f"(the {STRETCH_S:.0f} s of the fit part with the largest nominal residual)")

    def on_stretch(msg):
        say(f"  stretch: {msg}")
    sub, sub_nominal = stretch_engine(engine, nominal, i0, i1, on_stretch)
    found = search(sub, sub_nominal, {k: specs[k] for k in names}, on_stretch, max_findings, screen=True)
    kept, skipped = sent_on(found, names, t0, t1)
    on = [name for name in names if name in kept]
    say(f"long recording: {len(on)} of {len(names)} candidates go on to all data"
        + (f" ({', '.join(on)})" if on else ""))
    return Prescreen(t0, t1, kept, skipped, found)
