"""Non-finite samples in a recording: counted, located, skipped with a warning, or refused.

A NaN or inf in a recorded time, position or voltage (a sensor glitch, a
hand-edited CSV, a broken importer) would otherwise flow into every mean and
print "RMS nan".  :func:`finite_rows` is the one check the bag readers and the
diagnoser use: rows with a non-finite value are dropped and a
:class:`DataWarning` says how many and where; if fewer than ``minimum`` rows
remain, :class:`NonFiniteError` refuses the recording.  The ``ipb`` command
prints a DataWarning as ``ipb <tool>: warning: ...``.
"""
import warnings

import numpy as np

from .errors import IpbError


class NonFiniteError(IpbError, ValueError):
    """A recording with too few finite samples to use."""


class DataWarning(UserWarning):
    """Input data was repaired (non-finite samples skipped); the message says what and where."""


def finite_rows(t, *columns, what="samples", minimum=2):
    """Boolean mask of the rows of ``t`` and ``columns`` that are all finite.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s].
    *columns : array_like, shape (n,) or (n, k)
        Values of the same samples (positions [m, rad], voltages [V], ...).
    what : str
        Name of the data in messages, e.g. ``"run.mcap /ipb/joint_states"``.
    minimum : int
        Fewest finite rows accepted.

    Returns
    -------
    ndarray of bool, shape (n,)

    Warns
    -----
    DataWarning
        When some rows are dropped: their count, the first row index and its time.

    Raises
    ------
    NonFiniteError
        Fewer than ``minimum`` finite rows.
    """
    t = np.asarray(t, dtype=float)
    keep = np.isfinite(t)
    for col in columns:
        col = np.asarray(col, dtype=float).reshape(len(t), -1)
        keep &= np.all(np.isfinite(col), axis=1)
    bad = np.flatnonzero(~keep)
    if keep.sum() < minimum:
        raise NonFiniteError(f"{what}: only {int(keep.sum())} of {len(t)} samples are finite "
                             f"(NaN/inf in {len(bad)}); need at least {minimum}")
    if bad.size:
        first = bad[0]
        when = f"t={t[first]:.6f} s" if np.isfinite(t[first]) else "t non-finite"
        span = "" if bad.size == 1 else f", last at sample {bad[-1]}"
        warnings.warn(f"{what}: skipped {bad.size} of {len(t)} samples with NaN/inf "
                      f"(first at sample {first}, {when}{span})", DataWarning, stacklevel=2)
    return keep
