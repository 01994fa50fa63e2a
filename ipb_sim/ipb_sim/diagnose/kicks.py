"""Pushes: sudden jumps of the pendulum rate that no plant term describes.

A student tests a balancing controller by tapping the rod.  A tap is an
impulse: within a sample the pendulum rate jumps, the angle stays
continuous.  The plant model has no term for it, so inside a shooting
segment it leaves a residual that grows from the tap to the segment's end
(Coulomb friction, the best absorber, came out 34x its size in such a run).

Found on the nominal refit's angle residual (measured minus predicted, so
the model's own curvature is gone): at every sample a straight line is
fitted to the ``WINDOW_S`` before and the ``WINDOW_S`` after it; a push is
where the two slopes differ by more than ``MIN_JUMP_SIGMAS`` times their
robust scatter over the recording and by at least ``MIN_JUMP_RAD_S``, while
the two lines meet (the angle itself does not jump: that would be an
encoder slip) within ``MAX_LEVEL_SIGMAS`` of their level scatter and each
fits its window within ``MAX_MISFIT_RATIO`` of the median line misfit (a
step inside a window is no straight line).  Samples
whose windows reach over a shooting-segment boundary are skipped (each
segment starts afresh, so its residual kinks there by construction); the
engine therefore also looks at the residual of segments shifted by half a
segment, and merges what both show (:func:`merge_jumps`).

:class:`~.shooting.ShootingProblem` then starts a segment at each push and
does not tie the rates across it (``rec.meta["kicks"]``, times [s]).
"""
import numpy as np

#: Length of each line fit before and after a sample [s] (10 samples at 500 Hz).
WINDOW_S = 0.02
#: A rate jump must exceed this many robust standard deviations of all the jumps ...
MIN_JUMP_SIGMAS = 12.0
#: ... and this absolute size [rad/s] (below it a jump is as large as balancing's own).
MIN_JUMP_RAD_S = 0.1
#: The two lines must meet within this many robust standard deviations of their level gaps ...
MAX_LEVEL_SIGMAS = 6.0
#: ... and each must fit its window within this factor of the recording's median line misfit.
MAX_MISFIT_RATIO = 4.0


def _line_ends(r, w):
    """Least-squares lines through ``r[k-w:k]`` (left) and ``r[k:k+w]`` (right) of every sample ``k``.

    Returns ``(left_slope, left_end, right_slope, right_start, fit_rms)``:
    slopes in units of ``r`` per sample, both lines' values at ``k``, and the
    larger of the two lines' RMS misfit (``nan`` where a window leaves the
    array).  Cumulative sums keep it O(n).
    """
    r0 = float(np.mean(r))
    r = r - r0  # the sums stay small: no cancellation in the misfit
    n = r.size
    j = np.arange(w, dtype=float)
    jm = j.mean()
    sjj = float(np.sum((j - jm) ** 2))
    c0 = np.concatenate([[0.0], np.cumsum(r)])
    c1 = np.concatenate([[0.0], np.cumsum(r * np.arange(n))])
    c2 = np.concatenate([[0.0], np.cumsum(r * r)])
    # Window starting at index s: sum r, sum (i - s) r, sum r^2.
    s = np.arange(n - w + 1)
    sr = c0[s + w] - c0[s]
    sir = (c1[s + w] - c1[s]) - s * sr
    srr = c2[s + w] - c2[s]
    slope = (sir - jm * sr) / sjj
    mean = sr / w
    misfit = np.sqrt(np.maximum(srr - sr * mean - slope ** 2 * sjj, 0.0) / w)
    out = [np.full(n, np.nan) for _ in range(5)]
    k = np.arange(w, n - w + 1)
    out[0][k] = slope[k - w]
    out[1][k] = r0 + mean[k - w] + slope[k - w] * (w - jm)      # the left line at index k
    out[2][k] = slope[k]
    out[3][k] = r0 + mean[k] - slope[k] * jm                    # the right line at index k
    out[4][k] = np.maximum(misfit[k - w], misfit[k])
    return tuple(out)


def _robust_sigma(v):
    v = v[np.isfinite(v)]
    if v.size == 0:
        return 0.0
    return float(1.4826 * np.median(np.abs(v - np.median(v))))


def rate_jumps(t, residual, bounds=(), window_s=WINDOW_S):
    """Times [s] and sizes [rad/s] of pushes in an angle residual (see the module docstring).

    Parameters
    ----------
    t : ndarray (n,)
        Uniform sample times [s].
    residual : ndarray (n,)
        Angle residual, measured minus predicted [rad].
    bounds : sequence of int
        Sample indices where shooting segments start; windows over them are skipped.
    window_s : float
        Length of each line fit [s].

    Returns
    -------
    list of (float, float)
        ``(time, rate jump)`` of each push, in time order.
    """
    t = np.asarray(t, dtype=float)
    r = np.asarray(residual, dtype=float)
    n = r.size
    dt = float((t[-1] - t[0]) / (n - 1))
    w = max(5, int(round(window_s / dt)))
    if n < 4 * w:
        return []
    ls, le, rs, rb, misfit = _line_ends(r, w)
    jump = (rs - ls) / dt
    level = rb - le
    for b in bounds:
        lo, hi = max(0, int(b) - w + 1), min(n, int(b) + w)
        jump[lo:hi] = np.nan
        level[lo:hi] = np.nan
    s_jump, s_level = _robust_sigma(jump), _robust_sigma(level)
    typical_misfit = float(np.nanmedian(misfit))
    if not s_jump > 0:
        return []
    ok = np.isfinite(jump) & (np.abs(jump) > max(MIN_JUMP_SIGMAS * s_jump, MIN_JUMP_RAD_S))
    ok &= np.abs(level) <= MAX_LEVEL_SIGMAS * max(s_level, 1e-12)
    # Both sides straight: a step of the angle inside a window is no line (an encoder slip).
    ok &= misfit <= MAX_MISFIT_RATIO * max(typical_misfit, 1e-12)
    out = []
    k = 0
    idx = np.nonzero(ok)[0]
    while k < idx.size:
        # One push per run of flagged samples (within a window): its largest jump.
        group = [idx[k]]
        while k + 1 < idx.size and idx[k + 1] - group[-1] <= w:
            k += 1
            group.append(idx[k])
        best = max(group, key=lambda i: abs(jump[i]))
        out.append((float(t[best]), float(jump[best])))
        k += 1
    return out


def merge_jumps(a, b, dt, window_s=WINDOW_S):
    """Pushes found in either list, one per push: of two within ``window_s``, the larger jump."""
    out = []
    for tk, jk in sorted(list(a) + list(b)):
        if out and tk - out[-1][0] <= window_s + 0.5 * dt:
            if abs(jk) > abs(out[-1][1]):
                out[-1] = (tk, jk)
            continue
        out.append((tk, jk))
    return out
