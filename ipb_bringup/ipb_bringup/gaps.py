"""Missing samples in a recorded stream: how many, how many gaps, the longest and when.

A best-effort topic on a lossy network (or a recorder starved of CPU) loses
samples without an error anywhere; the stamps show it.  :func:`sample_gaps`
takes the stream's nominal period as the median stamp step and counts every
step longer than 1.5 periods as a gap of ``round(step / period) - 1``
missing samples.  Pure numpy; the bringup summary prints it.
"""
import numpy as np


def sample_gaps(t):
    """Gaps in the sample times ``t`` [s] (any order).

    Returns
    -------
    dict
        ``period`` [s] (median step), ``expected`` samples over the span,
        ``missing`` samples, ``gaps`` (number of steps > 1.5 periods),
        ``longest_s`` [s] (longest step) and ``longest_at`` [s] (time of
        the sample before it); all zero/NaN for fewer than 3 samples.
    """
    t = np.sort(np.asarray(t, dtype=float))
    out = {"period": float("nan"), "expected": len(t), "missing": 0, "gaps": 0,
           "longest_s": 0.0, "longest_at": float("nan")}
    if len(t) < 3:
        return out
    step = np.diff(t)
    period = float(np.median(step))
    if not period > 0:
        return out
    big = step > 1.5 * period
    missing = int(np.sum(np.rint(step[big] / period) - 1))
    k = int(np.argmax(step))
    out.update(period=period, expected=len(t) + missing, missing=missing, gaps=int(big.sum()),
               longest_s=float(step[k]), longest_at=float(t[k]))
    return out


def gap_text(name, t, t0=0.0):
    """One sentence on the gaps of stream ``name`` (``""`` when nothing is missing); times from ``t0``."""
    g = sample_gaps(t)
    if not g["missing"]:
        return ""
    return (f"{name}: {g['missing']} samples missing ({100 * g['missing'] / g['expected']:.1f} % of "
            f"{g['expected']} at {1 / g['period']:.0f} Hz) in {g['gaps']} gaps, the longest "
            f"{g['longest_s'] * 1e3:.0f} ms at t={g['longest_at'] - t0:.2f} s.")
