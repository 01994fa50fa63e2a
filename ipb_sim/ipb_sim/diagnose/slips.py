"""Find encoder slips in a residual: a step of the measured angle at a cart reversal.

A slip is a jump of the *measurement* (the pendulum itself is continuous),
so in the residual of any model that leaves it out it is a step at the
reversal, on top of what the model misses smoothly.  At each reversal the
residual on either side (``WINDOW_S``, shortened to half the distance to
the neighbouring reversals) is fitted by its own straight line; the step is
the difference of the two lines at the split, the split placed where the
step is most significant within ``SEARCH_S`` of the reversal (the detected
and the true turning point of a slowly reversing cart differ), its standard error from
the lines' scatter, inflated by the square root of the scatter's
autocorrelation time (the residual is not white).  A step is an event when

    |step| >= MIN_Z * stderr   and   |step| >= MIN_COUNTS encoder counts.

The sizes found here only start the fit (:mod:`.candidates` refines them
with every other parameter); whether slips are a finding at all is decided
by the held-out evidence like every other effect.
"""
import numpy as np

#: Half-width [s] of the residual window either side of a reversal.
WINDOW_S = 0.15
#: Fewest samples on each side of a reversal to measure a step.
MIN_SIDE = 8
#: Significance [standard errors] a step needs to count as a slip.
MIN_Z = 5.0
#: Smallest slip [encoder counts] reported (quantisation cannot show less).
MIN_COUNTS = 0.5
#: The step is looked for this far [s] either side of the reversal: where a slow cart turns,
#: the extremum of its quantised position is ill-defined by tens of ms.
SEARCH_S = 0.1


def _autocorrelation_time(r):
    r = r - r.mean()
    if r.size < 4 or not np.any(r):
        return 1.0
    ac = np.correlate(r, r, "full")[r.size - 1:]
    ac = ac / ac[0]
    neg = np.nonzero(ac <= 0)[0]
    end = neg[0] if neg.size else ac.size
    return float(max(1.0, 1.0 + 2.0 * np.sum(ac[1:end])))


def _line(tau, y):
    """Least-squares line ``y ~ c0 + c1 tau``: ``(c0, residual, [(X^T X)^-1]_00)`` in closed form."""
    n = tau.size
    st, stt = tau.sum(), tau @ tau
    det = n * stt - st * st
    sy, sty = y.sum(), tau @ y
    c0 = (stt * sy - st * sty) / det
    c1 = (n * sty - st * sy) / det
    return c0, y - (c0 + c1 * tau), stt / det


def step_at(t, r, k, lo, hi):
    """Step of ``r`` at sample ``k`` from lines fitted on ``[lo, k)`` and ``[k, hi)``: (step, stderr)."""
    c_lo, e_lo, v_lo = _line(t[lo:k] - t[k], r[lo:k])
    c_hi, e_hi, v_hi = _line(t[k:hi] - t[k], r[k:hi])
    e = np.concatenate([e_lo, e_hi])
    s2 = float(e @ e) / max(1, e.size - 4) * _autocorrelation_time(e)
    return float(c_hi - c_lo), float(np.sqrt((v_lo + v_hi) * s2))


def _best_step(t, r, k0, lo_lim, hi_lim, w, search):
    """The step of largest ``|step| / stderr`` at samples ``k0 - search .. k0 + search``."""
    best = None
    for k in range(max(lo_lim + MIN_SIDE, k0 - search), min(hi_lim - MIN_SIDE, k0 + search) + 1):
        lo, hi = max(lo_lim, k - w), min(hi_lim, k + w)
        if k - lo < MIN_SIDE or hi - k < MIN_SIDE:
            continue
        step, se = step_at(t, r, k, lo, hi)
        z = abs(step) / se if se > 0 else (np.inf if step else 0.0)
        if best is None or z > best[3]:
            best = (k, step, se, z)
    return best


def detect_slips(t, r, reversals, count, min_z=MIN_Z, min_counts=MIN_COUNTS, window_s=WINDOW_S,
                 search_s=SEARCH_S):
    """Slips in residual ``r`` [rad] at ``reversals`` [s].

    Parameters
    ----------
    t : array (n,)
        Sample times [s] (uniform).
    r : array (n,)
        Measured minus predicted angle [rad].
    reversals : array
        Cart reversal times [s].
    count : float
        One encoder count [rad].

    Returns
    -------
    times, sizes : arrays
        Reversal times [s] and step sizes [rad] of the slips found.
    table : list of dict
        Every reversal's ``time``, ``step`` [rad], ``stderr`` [rad] and whether it is a ``slip``.
    """
    t = np.asarray(t, dtype=float)
    r = np.asarray(r, dtype=float)
    rev = np.asarray(reversals, dtype=float)
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    times, sizes, table = [], [], []
    for j, tr in enumerate(rev):
        half = window_s
        lo_lim, hi_lim = 0, t.size
        if j > 0:
            half = min(half, 0.5 * (tr - rev[j - 1]))
            lo_lim = int(np.searchsorted(t, 0.5 * (tr + rev[j - 1])))
        if j + 1 < rev.size:
            half = min(half, 0.5 * (rev[j + 1] - tr))
            hi_lim = int(np.searchsorted(t, 0.5 * (tr + rev[j + 1])))
        k0 = int(np.searchsorted(t, tr))
        best = _best_step(t, r, k0, lo_lim, hi_lim, int(half / dt), int(min(search_s, half) / dt))
        if best is None:
            continue
        k, step, se, z = best
        slip = z >= min_z and abs(step) >= min_counts * count
        table.append({"time": float(t[k]), "reversal": float(tr), "step": step, "stderr": se,
                      "slip": bool(slip)})
        if slip:
            times.append(float(t[k]))
            sizes.append(step)
    return np.array(times), np.array(sizes), table
