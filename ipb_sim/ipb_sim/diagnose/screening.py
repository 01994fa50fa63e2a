"""Multi-start fits screened on a subsample: which basin the data are in, decided on part of them.

An effect with several start groups (:attr:`.catalogue.EffectSpec.start_groups`: a delay
of a few samples or of many, a lightly or a heavily damped belt) is fitted from the best
start of each group for :data:`.candidates.SCREEN_ITER` Levenberg-Marquardt steps, and
only the cheapest start goes on (:meth:`.candidates.Engine.fit`).  Those steps only rank
the basins, so they need not see every segment: :func:`subproblem` gives the contiguous
run of shooting segments, at least :data:`SCREEN_S` long, where the reference fit's
weighted residual is largest (where the missing physics shows most, whatever the
excitation: a chirp's fast part, the set-point steps of a balancing run), and the kept
start is then fitted on the whole fit part from the parameters its screen reached.

Why: on a 160 s balancing run without a hidden effect (``benchmarks/diagnose_profile.py
--loop closed --duration 160``) the screens of the delay and the belt, alone and in the
pairs, were 3 x 3 Jacobians of the whole 112 s fit part each, about a quarter of the
diagnosis; on :data:`SCREEN_S` they cost a constant, whatever the recording's length.
A fit part not longer than ``LONGER_THAN`` times :data:`SCREEN_S` is screened whole.
"""
import math

import numpy as np

from .shooting import ShootingProblem

#: Shortest stretch of the fit part [s] the start groups of a multi-start fit are screened on.
SCREEN_S = 10.0
#: A fit part at most this many times :data:`SCREEN_S` long is screened whole (little to gain).
LONGER_THAN = 1.2


def window(bounds, dt, residual, weights, signals, length_s=SCREEN_S):
    """Segments ``(first, stop)`` of the run, at least ``length_s`` long, with the largest residual.

    Parameters
    ----------
    bounds : int array
        Segment boundaries (sample indices) of the whole fit part's shooting problem.
    dt : float
        Sample interval [s].
    residual : array (n, 2)
        The reference fit's residual on the fit part [m, rad].
    weights : array (2,)
        ``1 / sigma`` per signal [1/m, 1/rad].
    signals : sequence of int
        The measured signals (0 = x, 1 = theta).
    length_s : float
        Shortest run [s].

    Returns
    -------
    tuple of int or None
        Indices ``first <= j < stop`` of the segments, or ``None`` when the fit part is at
        most :data:`LONGER_THAN` times ``length_s`` long (screen it whole).
    """
    bounds = np.asarray(bounds)
    if (bounds[-1] - bounds[0]) * dt <= LONGER_THAN * length_s or bounds.size < 3:
        return None
    ss = np.zeros(residual.shape[0])
    for s in signals:
        ss += (residual[:, s] * weights[s]) ** 2
    cum = np.concatenate([[0.0], np.cumsum(ss)])
    per_segment = cum[bounds[1:]] - cum[bounds[:-1]]
    count = min(bounds.size - 1, max(1, int(math.ceil(length_s / (float(np.median(np.diff(bounds))) * dt)))))
    if count >= bounds.size - 1:
        return None
    runs = np.convolve(per_segment, np.ones(count), mode="valid")
    first = int(np.argmax(runs))
    return first, first + count


def subproblem(prob, states, residual, segment_s):
    """The screening problem of whole-fit-part problem ``prob`` and its segment states.

    Parameters
    ----------
    prob : ShootingProblem
        The fit part's problem.
    states : array (n_segments, n_states)
        ``prob``'s segment states to start from.
    residual : array (n, 2)
        The reference fit's residual on the fit part (picks the stretch, :func:`window`).
    segment_s : float
        Shooting segment length [s] (the engine's, so the stretch keeps the layout).

    Returns
    -------
    sub : ShootingProblem
        On the stretch of :func:`window`, or ``prob`` itself when the fit part is short.
    sub_states : array
        Its segment states: ``states``' of those segments (``None``, the smoothed data's,
        if the stretch's own segmentation has another count).
    """
    run = window(prob.bounds, prob.rec.dt, residual, prob.weights, prob.signals)
    if run is None:
        return prob, states
    first, stop = run
    i0, i1 = int(prob.bounds[first]), int(prob.bounds[stop])
    rec = prob.rec.slice(i0, i1 + 1, " [screen]")
    sub = ShootingProblem(prob.model, rec, prob.weights, segment_s, prob.stride)
    if sub.n_segments == stop - first and np.asarray(states).shape[0] == prob.n_segments:
        return sub, np.asarray(states)[first:stop].copy()  # boundaries within a sample of prob's
    return sub, None
