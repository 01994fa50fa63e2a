"""Recordings from other tools (CSV, MATLAB .mat) -> the ipb contract's arrays and bag.

Pure logic behind ``ipb bag import`` (:mod:`ipb_sim.cli_import`); no ROS.

Column expressions
------------------
Every signal is named by an expression:

* ``NAME`` — a CSV column (by its header; a file without a header has
  columns ``c0``, ``c1``, ...) or a MATLAB variable holding a vector;
* ``NAME[i]`` — signal ``i`` (counted from 0) of a MATLAB matrix; the sample
  axis is the longer one, so ``Y[0]`` is row 0 of a 2 x N array or column 0
  of an N x 2 array;
* a MATLAB cell array is a list of *segments*, each a vector or matrix as
  above; ``A+B`` concatenates the segments of ``A`` then ``B``
  (``Y_id[0]+Y_vad[0]``); cells are taken in MATLAB's column-major order;
* a number (``0``) — a constant, e.g. ``--x 0`` for a cart held fixed or
  ``--voltage 0`` for a free swing with no input.

All non-constant signals must have the same segments (count and lengths) as
the angle.  ``segments`` then picks segments by index (after concatenation)
and ``every`` keeps every n-th sample.

Angle convention
----------------
The contract's ``theta`` is 0 hanging, counter-clockwise positive seen from
the camera.  The source angle is converted as
``theta = sign * unit * theta_src + (0 if zero == "hanging" else pi)`` and
then shifted by the whole number of turns that puts its median in
``(-pi, pi]`` (a free swing about hanging comes out about 0; a shift by whole
turns never breaks continuity).  ``sign = -1`` when the source's positive
direction is clockwise seen from our camera side.
"""
import csv
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from ipb_msgs.errors import IpbError


class ImportSpecError(IpbError, ValueError):
    """The source file is unreadable or the column mapping does not fit it."""


_TERM = re.compile(r"^\s*([A-Za-z_][\w.]*)\s*(?:\[\s*(\d+)\s*\])?\s*$")


@dataclass
class Table:
    """Signals of a source file: name -> list of segments, each an ``(n, k)`` array."""

    source: str
    variables: dict = field(default_factory=dict)
    unusable: dict = field(default_factory=dict)  # name -> why it cannot be a signal

    def names(self):
        return sorted(self.variables)


@dataclass
class ColumnSpec:
    """How to map a table's signals to the contract (see the module docstring).

    ``theta`` is required; ``time`` or ``rate`` [Hz] gives the sample times;
    ``x``, ``x_dot``, ``theta_dot``, ``voltage`` are optional expressions.
    ``x_scale`` multiplies ``x`` and ``x_dot`` into metres; ``theta_unit`` is
    ``"rad"`` or ``"deg"``; ``time_scale`` multiplies times into seconds.
    """

    theta: str
    time: str = None
    rate: float = None
    x: str = None
    theta_dot: str = None
    x_dot: str = None
    voltage: str = None
    theta_zero: str = "hanging"
    theta_sign: float = 1.0
    theta_unit: str = "rad"
    x_scale: float = 1.0
    time_scale: float = 1.0
    segments: tuple = None
    every: int = 1


@dataclass
class ImportedRecording:
    """Contract arrays: ``t`` (n,) [s], ``position`` (n, 2) [x m, theta rad],
    ``velocity`` (n, 2) or None [m/s, rad/s], ``voltage`` (n,) [V]."""

    t: np.ndarray
    position: np.ndarray
    velocity: np.ndarray
    voltage: np.ndarray
    notes: list = field(default_factory=list)


def _as_segment(name, value):
    """A numeric MATLAB value as an ``(n, k)`` float array with samples along axis 0."""
    arr = np.asarray(value)
    if arr.dtype == object or arr.dtype.names is not None:
        raise ImportSpecError(f"{name} is a struct or nested cell; export its arrays as plain "
                              "variables or cells of arrays")
    if not np.issubdtype(arr.dtype, np.number) and arr.dtype != bool:
        raise ImportSpecError(f"{name} is not numeric (dtype {arr.dtype})")
    if np.iscomplexobj(arr):
        raise ImportSpecError(f"{name} holds complex numbers; a signal must be real")
    arr = np.squeeze(arr.astype(float))
    if arr.ndim == 0:
        arr = arr.reshape(1)
    if arr.ndim == 1:
        return arr.reshape(-1, 1)
    if arr.ndim != 2:
        raise ImportSpecError(f"{name} has {arr.ndim} dimensions; only vectors and matrices are supported")
    return arr if arr.shape[0] >= arr.shape[1] else arr.T


def read_mat(path):
    """Load a MATLAB v4-v7 ``.mat`` file as a :class:`Table` (cells become segments)."""
    import scipy.io

    try:
        data = scipy.io.loadmat(str(path), squeeze_me=False)
    except FileNotFoundError:
        raise ImportSpecError(f"{path}: no such file") from None
    except NotImplementedError:
        raise ImportSpecError(f"{path}: MATLAB v7.3 (HDF5) files are not supported; "
                              "save with -v7 or export CSV") from None
    except Exception as exc:  # scipy raises several types for a corrupt file
        raise ImportSpecError(f"{path}: not a readable .mat file ({exc})") from None
    table = Table(source=str(path))
    for name, value in data.items():
        if name.startswith("__"):
            continue
        if isinstance(value, np.ndarray) and value.dtype == object:
            try:
                table.variables[name] = [_as_segment(f"{name}{{{i + 1}}}", cell)
                                         for i, cell in enumerate(value.ravel(order="F"))]
            except ImportSpecError as exc:
                table.unusable[name] = str(exc)  # only matters if a column names it
        else:
            try:
                table.variables[name] = [_as_segment(name, value)]
            except ImportSpecError as exc:
                table.unusable[name] = str(exc)
    return table


def read_csv(path, delimiter=None):
    """Load a CSV/TSV file as a :class:`Table` of one-segment columns.

    The delimiter is sniffed unless given; a first row that is not all numbers
    is the header, otherwise columns are called ``c0``, ``c1``, ...  Empty
    cells become NaN.
    """
    try:
        text = Path(path).read_text(errors="replace")
    except OSError as exc:
        raise ImportSpecError(f"{path}: cannot read ({exc.strerror})") from None
    lines = [ln for ln in text.splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise ImportSpecError(f"{path}: no data rows")
    if delimiter is None:
        try:
            delimiter = csv.Sniffer().sniff(lines[0] + "\n" + "\n".join(lines[1:5]),
                                            delimiters=",;\t ").delimiter
        except csv.Error:
            delimiter = ","
    rows = list(csv.reader(lines, delimiter=delimiter, skipinitialspace=True))
    rows = [[c for c in r if c != ""] if delimiter == " " else r for r in rows]

    def numbers(row):
        try:
            return [float(c) if c.strip() else math.nan for c in row]
        except ValueError:
            return None

    header = None
    if numbers(rows[0]) is None:
        header = [h.strip() for h in rows[0]]
        rows = rows[1:]
    if not rows:
        raise ImportSpecError(f"{path}: a header but no data rows")
    width = len(header) if header else len(rows[0])
    values = []
    for k, row in enumerate(rows, start=2 if header else 1):
        nums = numbers(row)
        if nums is None or len(nums) != width:
            raise ImportSpecError(f"{path}: row {k} has {len(row)} cells or a non-number "
                                  f"(expected {width} numbers)")
        values.append(nums)
    arr = np.array(values, dtype=float)
    names = header or [f"c{i}" for i in range(width)]
    return Table(source=str(path),
                 variables={n: [arr[:, i:i + 1]] for i, n in enumerate(names)})


def read_table(path, delimiter=None):
    """:func:`read_mat` for ``.mat`` files, :func:`read_csv` otherwise."""
    if not Path(path).exists():
        raise ImportSpecError(f"{path}: no such file")
    if str(path).lower().endswith(".mat"):
        return read_mat(path)
    return read_csv(path, delimiter)


def _constant(expr):
    try:
        value = float(expr)
    except (TypeError, ValueError):
        return None
    if not math.isfinite(value):
        raise ImportSpecError(f"constant {expr!r} is not finite")
    return value


def evaluate(table, expr):
    """Segments (list of 1-D arrays) named by ``expr``, or a float for a constant."""
    value = _constant(expr)
    if value is not None and expr.strip() not in table.variables:
        return value
    segments = []
    for term in str(expr).split("+"):
        match = _TERM.match(term)
        if not match:
            raise ImportSpecError(f"bad column expression {term!r} (use NAME, NAME[i] or A+B)")
        name, index = match.group(1), match.group(2)
        if name in table.unusable:
            raise ImportSpecError(f"{table.source}: {table.unusable[name]}")
        if name not in table.variables:
            known = ", ".join(table.names()[:12])
            raise ImportSpecError(f"{table.source} has no column or variable {name!r} (has: {known})")
        for seg in table.variables[name]:
            if index is None:
                if seg.shape[1] != 1:
                    raise ImportSpecError(f"{name} has {seg.shape[1]} signals per sample; "
                                          f"pick one with {name}[0] .. {name}[{seg.shape[1] - 1}]")
                segments.append(seg[:, 0])
            else:
                i = int(index)
                if i >= seg.shape[1]:
                    raise ImportSpecError(f"{name}[{i}]: {name} has only {seg.shape[1]} signals "
                                          "(indices count from 0)")
                segments.append(seg[:, i])
    return segments


def _conform(label, value, lengths):
    """Segments of ``value`` matching ``lengths``, constants broadcast."""
    if isinstance(value, float):
        return [np.full(n, value) for n in lengths]
    got = [s.size for s in value]
    if got != lengths:
        raise ImportSpecError(f"{label} has segments of {got} samples but theta has {lengths}")
    return value


def build_recording(table, spec):
    """Apply a :class:`ColumnSpec` to a :class:`Table`; returns a :class:`ImportedRecording`."""
    if spec.theta_zero not in ("hanging", "upright"):
        raise ImportSpecError(f"theta zero must be hanging or upright, got {spec.theta_zero!r}")
    if spec.theta_sign not in (1.0, -1.0, 1, -1):
        raise ImportSpecError(f"theta sign must be +1 or -1, got {spec.theta_sign!r}")
    if spec.theta_unit not in ("rad", "deg"):
        raise ImportSpecError(f"theta unit must be rad or deg, got {spec.theta_unit!r}")
    if int(spec.every) < 1:
        raise ImportSpecError(f"every must be >= 1, got {spec.every!r}")
    theta_src = evaluate(table, spec.theta)
    if isinstance(theta_src, float):
        raise ImportSpecError("theta must be a column, not a constant")
    lengths = [s.size for s in theta_src]
    notes = []
    signals = {"theta": theta_src}
    for label in ("x", "theta_dot", "x_dot", "voltage", "time"):
        expr = getattr(spec, label)
        if expr is not None:
            signals[label] = _conform(label, evaluate(table, expr), lengths)
    if "time" not in signals:
        if spec.rate is None or not spec.rate > 0:
            raise ImportSpecError("give the sample times (a time column) or a positive rate [Hz]")
        start = np.cumsum([0] + lengths[:-1])
        signals["time"] = [(k0 + np.arange(n)) / float(spec.rate) for k0, n in zip(start, lengths)]
    for label, default in (("x", 0.0), ("voltage", 0.0)):
        if label not in signals:
            signals[label] = _conform(label, default, lengths)
            notes.append(f"no {label} column: {label} = 0 throughout")
    chosen = range(len(lengths)) if spec.segments is None else spec.segments
    for i in chosen:
        if not 0 <= i < len(lengths):
            raise ImportSpecError(f"segment {i} does not exist (have 0 .. {len(lengths) - 1})")
    if len(chosen) == 0:
        raise ImportSpecError("no segments selected")
    step = int(spec.every)
    joined = {k: np.concatenate([v[i] for i in chosen])[::step] for k, v in signals.items()}
    t = joined["time"] * float(spec.time_scale)
    for label, arr in joined.items():
        bad = int(np.count_nonzero(~np.isfinite(arr)))
        if bad:
            raise ImportSpecError(f"{label} has {bad} non-finite values (first at sample "
                                  f"{int(np.argmax(~np.isfinite(arr)))})")
    if t.size < 2 or np.any(np.diff(t) <= 0):
        k = int(np.argmax(np.diff(t) <= 0)) if t.size >= 2 else 0
        raise ImportSpecError(f"times must be strictly increasing (sample {k + 1}: "
                              f"{float(t[min(k + 1, t.size - 1)])!r} after {float(t[k])!r})")
    if t[0] < 0:  # a bag's stamps and log times count from 1970: none is negative
        raise ImportSpecError(f"times must not be negative (the first is {float(t[0])!r} s); "
                              "shift the time column")
    unit = math.pi / 180.0 if spec.theta_unit == "deg" else 1.0
    sign = float(spec.theta_sign)
    theta = sign * unit * joined["theta"] + (0.0 if spec.theta_zero == "hanging" else math.pi)
    turns = round(float(np.median(theta)) / (2 * math.pi))
    if turns:
        theta = theta - 2 * math.pi * turns
        notes.append(f"theta shifted by {-turns:+d} turn(s) to put its median in (-pi, pi]")
    x = float(spec.x_scale) * joined["x"]
    velocity = None
    if "theta_dot" in joined or "x_dot" in joined:
        theta_dot = sign * unit * joined["theta_dot"] if "theta_dot" in joined else np.full(t.size, np.nan)
        if "x_dot" in joined:
            x_dot = float(spec.x_scale) * joined["x_dot"]
        else:
            x_dot = np.zeros(t.size) if spec.x is None or _constant(spec.x) is not None \
                else np.full(t.size, np.nan)
        velocity = np.stack([x_dot, theta_dot], axis=1)
    return ImportedRecording(t=t, position=np.stack([x, theta], axis=1), velocity=velocity,
                     voltage=joined["voltage"], notes=notes)


def write_bag(path, recording):
    """Write a :class:`ImportedRecording` as an MCAP bag with ``/ipb/joint_states`` and ``/ipb/motor/voltage``.

    Each sample becomes one JointState stamped (and logged) at ``t`` and one
    Float64 logged at ``t``.  Returns the number of messages written.
    """
    from ipb_msgs.bag import BagWriter
    from ipb_msgs import contract

    rec = recording
    with BagWriter(path) as writer:
        for k in range(rec.t.size):
            t = float(rec.t[k])
            writer.write_joint_state(contract.JOINT_STATES, t, rec.position[k],
                                     None if rec.velocity is None else rec.velocity[k])
            writer.write_float64(contract.MOTOR_VOLTAGE, t, rec.voltage[k])
        return writer.count
