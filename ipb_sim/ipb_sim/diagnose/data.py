"""Recordings as arrays: bag -> ``(t, [x, theta], u)`` on a uniform time grid.

A bag holds ``/ipb/joint_states`` (positions [x m, theta rad]) and, for a
driven rig, ``/ipb/motor/voltage`` (V, or the actuator's input unit).  Stamps
jitter, so the positions are resampled onto a uniform grid at the median
sample interval (linear interpolation) and the input becomes the mean
of the held commands over each grid interval (:func:`interval_mean`), which
the plant then holds on that interval.
"""
from dataclasses import dataclass, field

import numpy as np

from .errors import DiagnoseError

#: Fewest samples a recording needs to be diagnosed (about 1 s at 500 Hz).
MIN_SAMPLES = 400


@dataclass
class Recording:
    """A recording on a uniform grid.

    Attributes
    ----------
    t : ndarray (n,)
        Times [s], uniform, starting anywhere.
    q : ndarray (n, 2)
        Measured ``[x m, theta rad]``.
    u : ndarray (n,)
        Input held on ``[t[k], t[k+1])`` [V or input unit].
    name : str
        Where it came from (for reports).
    """

    t: np.ndarray
    q: np.ndarray
    u: np.ndarray
    name: str = "recording"
    meta: dict = field(default_factory=dict)

    def __post_init__(self):
        self.t = np.asarray(self.t, dtype=float)
        self.q = np.asarray(self.q, dtype=float).reshape(-1, 2)
        self.u = np.asarray(self.u, dtype=float).reshape(-1)
        n = self.t.size
        if self.q.shape[0] != n or self.u.size != n:
            raise DiagnoseError(f"recording {self.name}: t, q and u lengths differ "
                                f"({n}, {self.q.shape[0]}, {self.u.size})")
        if n < 20:
            raise DiagnoseError(f"recording {self.name}: only {n} samples")
        if not (np.all(np.isfinite(self.t)) and np.all(np.isfinite(self.q)) and np.all(np.isfinite(self.u))):
            raise DiagnoseError(f"recording {self.name}: non-finite values")
        if np.any(np.diff(self.t) <= 0):
            raise DiagnoseError(f"recording {self.name}: times are not increasing")

    @property
    def dt(self):
        """Sample interval [s]."""
        return float((self.t[-1] - self.t[0]) / (self.t.size - 1))

    @property
    def duration(self):
        """Length [s]."""
        return float(self.t[-1] - self.t[0])

    def slice(self, i0, i1, suffix=""):
        """Samples ``i0 .. i1 - 1`` as a new recording."""
        return Recording(self.t[i0:i1], self.q[i0:i1], self.u[i0:i1], self.name + suffix, dict(self.meta))

    def split(self, fit_fraction=0.7):
        """``(fit, held_out)``: the first ``fit_fraction`` of the samples and the rest."""
        cut = int(round(self.t.size * fit_fraction))
        return self.slice(0, cut, " [fit]"), self.slice(cut, self.t.size, " [held out]")


def uniform_recording(t, q, t_u=None, u=None, name="recording", dt=None):
    """Resample jittered samples onto a uniform grid.

    Parameters
    ----------
    t : array (n,)
        Stamps [s] of the position samples (any order; duplicates dropped).
    q : array (n, 2)
        Positions ``[x m, theta rad]``; theta is unwrapped.
    t_u, u : arrays, optional
        Stamps [s] and values of the input commands; zero input when absent.
    dt : float, optional
        Grid interval [s]; the median stamp interval by default.
    """
    t = np.asarray(t, dtype=float).reshape(-1)
    q = np.asarray(q, dtype=float).reshape(-1, 2)
    if t.size != q.shape[0]:
        raise DiagnoseError(f"recording {name}: {t.size} stamps but {q.shape[0]} positions")
    if t.size < MIN_SAMPLES:
        raise DiagnoseError(f"recording {name}: only {t.size} joint-state samples, need at least {MIN_SAMPLES}")
    good = np.isfinite(t) & np.all(np.isfinite(q), axis=1)
    t, q = t[good], q[good]
    order = np.argsort(t, kind="stable")
    t, q = t[order], q[order]
    keep = np.concatenate([[True], np.diff(t) > 0])
    t, q = t[keep], q[keep]
    if t.size < MIN_SAMPLES:
        raise DiagnoseError(f"recording {name}: only {t.size} usable joint-state samples")
    q[:, 1] = np.unwrap(q[:, 1])
    t0 = t[0]
    if dt is None:
        dt, t0 = sample_clock(t)
    if not dt > 0:
        raise DiagnoseError(f"recording {name}: cannot find a sample interval")
    t0 = max(t0, t[0])
    grid = t0 + dt * np.arange(int(np.floor((t[-1] - t0) / dt + 1e-9)) + 1)
    qg = np.stack([np.interp(grid, t, q[:, 0]), np.interp(grid, t, q[:, 1])], axis=1)
    ug = np.zeros_like(grid)
    if u is not None and np.size(u):
        t_u = np.asarray(t_u, dtype=float).reshape(-1)
        u = np.asarray(u, dtype=float).reshape(-1)
        ok = np.isfinite(t_u) & np.isfinite(u)
        t_u, u = t_u[ok], u[ok]
        order = np.argsort(t_u, kind="stable")
        t_u, u = t_u[order], u[order]
        if t_u.size:
            ug = interval_mean(t_u, u, grid)
    return Recording(grid, qg, ug, name)


def interval_mean(t_u, u, grid):
    """Mean over each grid interval ``[grid[k], grid[k+1])`` of the held commands ``u`` at ``t_u``.

    The command is 0 before its first stamp.  Grid and command ticks come from
    the same clock but the fitted grid is off by microseconds, so picking "the
    command at grid[k]" can take the previous command at a step (a whole
    sample of the wrong voltage); the interval mean is what the plant feels
    and is exact for any offset.
    """
    knots = np.concatenate([[0.0], np.cumsum(np.diff(t_u) * u[:-1])])

    def integral(s):
        k = np.searchsorted(t_u, s, side="right") - 1
        inside = k >= 0
        kc = np.clip(k, 0, None)
        return np.where(inside, knots[kc] + (s - t_u[kc]) * u[kc], 0.0)

    dt = np.diff(grid)
    ends = np.append(grid[1:], grid[-1] + (dt[-1] if dt.size else 0.0))
    width = ends - grid
    return (integral(ends) - integral(grid)) / np.where(width > 0, width, 1.0)


def sample_clock(t):
    """Sample interval and start ``(dt, t0)`` [s] of jittered stamps ``t``.

    The median interval alone drifts (its error, ~1e-7 of a 2 ms interval,
    adds up to milliseconds over a long recording), so each stamp is given its
    sample number (intervals rounded to whole medians, which also counts
    dropped samples) and ``t = t0 + dt k`` is fitted by least squares.
    """
    d = np.diff(t)
    dt0 = float(np.median(d))
    if not dt0 > 0:
        return dt0, float(t[0])
    k = np.concatenate([[0.0], np.cumsum(np.maximum(1.0, np.round(d / dt0)))])
    A = np.stack([np.ones_like(k), k], axis=1)
    (t0, dt), *_ = np.linalg.lstsq(A, t, rcond=None)
    return float(dt), float(t0)


def load_bag_recording(path, needs_input=True):
    """Read a bag (MCAP) into a uniform :class:`Recording`.

    Parameters
    ----------
    path : str or Path
        The bag.
    needs_input : bool
        Whether the rig is driven, so the voltage topic must be present.

    Raises
    ------
    DiagnoseError
        The bag cannot be read, or lacks the joint states (or the input of a driven rig).
    """
    from pathlib import Path

    from ipb_msgs import contract
    from ipb_msgs.finite import finite_rows

    from .. import loop_recording
    try:
        from ipb_msgs.bag import BagError, joint_state_arrays, read_bag
    except ImportError as exc:
        raise DiagnoseError(f"cannot read bags: {exc}") from None
    if not Path(path).is_file():
        raise DiagnoseError(f"{path}: no such file")
    try:
        data = read_bag(str(path), list(loop_recording.TOPICS))
        if not data.get(contract.JOINT_STATES):
            raise DiagnoseError(f"{path}: no {contract.JOINT_STATES} messages")
        t, pos, _vel = joint_state_arrays(data[contract.JOINT_STATES])
        volt = data.get(contract.MOTOR_VOLTAGE) or []
        t_u = np.array([m[0] for m in volt], dtype=float)
        u = np.array([m[1].data for m in volt], dtype=float)
    except BagError as exc:
        raise DiagnoseError(str(exc).splitlines()[0]) from None
    except DiagnoseError:
        raise
    except Exception as exc:  # noqa: BLE001 - a decoder failure means a corrupt message
        raise DiagnoseError(f"{path}: cannot decode ({type(exc).__name__}: {exc})".splitlines()[0]) from None
    if needs_input and u.size == 0:
        raise DiagnoseError(f"{path}: no {contract.MOTOR_VOLTAGE} messages (the rig is driven)")
    keep = finite_rows(t, pos, what=f"{path} {contract.JOINT_STATES}")
    t, pos = t[keep], pos[keep]
    if u.size:
        keep = finite_rows(t_u, u, what=f"{path} {contract.MOTOR_VOLTAGE}", minimum=1 if needs_input else 0)
        t_u, u = t_u[keep], u[keep]
    rec = uniform_recording(t, pos, t_u, u, name=Path(path).name)
    if data.get(loop_recording.STATUS_TOPIC):  # a controlled run: keep what its replay needs
        try:
            rec.meta["loop"] = loop_recording.from_bag_data(data, rec.name)
        except (BagError, loop_recording.LoopRecordingError):
            pass  # the closed-loop section is then left out; the diagnosis needs none of it
    return rec
