"""Closed-loop key performance indicators (thesis section 5.2.1.1), pure numpy.

For a recovery from an initial deviation ``d0`` of the pendulum from upright
(the tests of thesis section 3.6 and issue 4), on the deviation signal
``y(t) = theta(t) - pi`` [deg] with target 0:

* **rise time** (10-90 %): from the first time ``y`` has covered 10 % of the
  way from ``d0`` to the target to the first time it has covered 90 %;
* **settling time** (5 %): the time after which ``|y|`` stays within 5 % of
  ``|d0|`` to the end of the record (the thesis's "bounded within 95 % of
  the mean position"; the mean position is the upright target);
* **maximum overshoot**: the largest excursion past the target, on the side
  opposite to ``d0`` [deg] (and as a fraction of ``|d0|``);
* **peak cart excursion**: ``max |x(t) - x(0)|`` [m];
* **peak voltage**: ``max |V|`` [V] over the record.

A record in which the pendulum leaves ``fall_deg`` (30 deg, the thesis's
give-up angle) is reported as fallen, with no settling time.
"""
import math

import numpy as np
from ipb_msgs.errors import IpbError


class KPIError(IpbError, ValueError):
    """The signals cannot be evaluated (empty, mismatched, non-finite)."""


def _clean(t, y, what):
    t = np.asarray(t, dtype=float).reshape(-1)
    y = np.asarray(y, dtype=float).reshape(-1)
    if t.size < 2 or t.shape != y.shape:
        raise KPIError(f"{what}: need at least two samples with matching times")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(y))):
        raise KPIError(f"{what}: non-finite samples")
    if np.any(np.diff(t) < 0):
        raise KPIError(f"{what}: times must not decrease")
    return t, y


def rise_time(t, y, target=0.0, low=0.1, high=0.9):
    """10-90 % rise time [s] of ``y`` from ``y[0]`` toward ``target``; None if never reached."""
    t, y = _clean(t, y, "rise_time")
    d0 = y[0] - target
    if d0 == 0:
        return None
    progress = (y[0] - y) / d0  # 0 at the start, 1 at the target
    above_low = np.flatnonzero(progress >= low)
    above_high = np.flatnonzero(progress >= high)
    if above_low.size == 0 or above_high.size == 0:
        return None
    return float(t[above_high[0]] - t[above_low[0]])


def settling_time(t, y, target=0.0, band=0.05, reference=None):
    """Time [s] from ``t[0]`` after which ``|y - target| <= band * |reference|`` to the end.

    ``reference`` defaults to the initial deviation ``y[0] - target``.
    Returns None when the last sample is outside the band (not settled).
    """
    t, y = _clean(t, y, "settling_time")
    ref = (y[0] - target) if reference is None else reference
    tol = band * abs(ref)
    outside = np.flatnonzero(np.abs(y - target) > tol)
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == y.size - 1:
        return None
    return float(t[last + 1] - t[0])


def overshoot(t, y, target=0.0):
    """Largest excursion [units of y] past ``target`` on the side opposite to ``y[0]``."""
    t, y = _clean(t, y, "overshoot")
    side = math.copysign(1.0, y[0] - target) if y[0] != target else 1.0
    return float(max(0.0, np.max(-(y - target) * side)))


def recovery_kpis(t, theta, x, t_u=None, u=None, fall_deg=30.0, band=0.05):
    """All KPIs of a recovery from the initial deviation.

    Parameters
    ----------
    t : array
        Sample times [s] of ``theta`` and ``x``.
    theta : array
        Pendulum angle [rad] (pi upright, contract convention).
    x : array
        Cart position [m].
    t_u, u : array, optional
        Voltage command times [s] and values [V].
    fall_deg : float
        Deviation [deg] beyond which the pendulum counts as fallen.

    Returns
    -------
    dict
        ``initial_deviation_deg``, ``rise_time_s``, ``settling_time_s``,
        ``overshoot_deg``, ``overshoot_ratio``, ``peak_deviation_deg``,
        ``peak_cart_excursion_m``, ``peak_voltage_v``, ``fallen``,
        ``duration_s``.  Times are None where undefined.
    """
    t, theta = _clean(t, theta, "theta")
    _, x = _clean(t, x, "x")
    dev = np.degrees(np.remainder(theta, 2 * math.pi) - math.pi)  # theta - pi wrapped to [-pi, pi)
    fallen = bool(np.any(np.abs(dev) > fall_deg))
    d0 = float(dev[0])
    over = overshoot(t, dev)
    out = {
        "initial_deviation_deg": d0,
        "rise_time_s": None if fallen else rise_time(t, dev),
        "settling_time_s": None if fallen else settling_time(t, dev, band=band),
        "overshoot_deg": over,
        "overshoot_ratio": over / abs(d0) if d0 else None,
        "peak_deviation_deg": float(np.max(np.abs(dev))),
        "peak_cart_excursion_m": float(np.max(np.abs(x - x[0]))),
        "peak_voltage_v": None,
        "fallen": fallen,
        "duration_s": float(t[-1] - t[0]),
    }
    if u is not None:
        u = np.asarray(u, dtype=float).reshape(-1)
        if u.size:
            if t_u is not None:
                t_u = np.asarray(t_u, dtype=float).reshape(-1)
                u = u[(t_u >= t[0]) & (t_u <= t[-1])] if t_u.shape == u.shape else u
            finite = u[np.isfinite(u)]
            out["peak_voltage_v"] = float(np.max(np.abs(finite))) if finite.size else None
    return out


def targets_for(theta0_deg, small_max_deg=3.0):
    """``(settle_max_s, cart_max_m)`` of the thesis section 2.6.2 targets for a lean of ``theta0_deg``.

    Up to ``small_max_deg`` (the 1-3 deg cases): 2 s and 0.10 m; beyond
    (the 5-15 deg cases): 5 s and 0.20 m.
    """
    return (2.0, 0.10) if abs(theta0_deg) <= small_max_deg + 1e-9 else (5.0, 0.20)


def meets_targets(kpis, small_max_deg=3.0):
    """Check KPIs against the thesis section 2.6.2 targets (issue 4).

    From <= ``small_max_deg`` (1-3 deg): settle in <= 2 s, cart <= 0.10 m;
    larger (5-15 deg): settle in <= 5 s, cart <= 0.20 m; always: not
    fallen, overshoot no larger than the initial deviation.  Returns
    ``(ok, reasons)`` with the failed criteria.
    """
    settle_max, cart_max = targets_for(kpis["initial_deviation_deg"], small_max_deg)
    reasons = []
    if kpis["fallen"]:
        reasons.append("fell")
    ts = kpis["settling_time_s"]
    if ts is None or ts > settle_max:
        reasons.append(f"settling {'never' if ts is None else f'{ts:.2f} s'} > {settle_max:g} s")
    if kpis["overshoot_deg"] > abs(kpis["initial_deviation_deg"]):
        reasons.append(f"overshoot {kpis['overshoot_deg']:.2f} deg beyond the initial deviation")
    if kpis["peak_cart_excursion_m"] > cart_max:
        reasons.append(f"cart {kpis['peak_cart_excursion_m']:.3f} m > {cart_max:g} m")
    return not reasons, reasons


def target_ratio(kpis, small_max_deg=3.0):
    """Worst ratio of a KPI to its target: ``max(settling / max, cart / max, overshoot / |d0|)``.

    At most 1 when the settling, cart and overshoot targets are met; inf
    when the pendulum fell or never settled.  The motor search ranks
    tunings by it (smallest = most margin).
    """
    settle_max, cart_max = targets_for(kpis["initial_deviation_deg"], small_max_deg)
    ts = kpis["settling_time_s"]
    if kpis["fallen"] or ts is None:
        return math.inf
    d0 = abs(kpis["initial_deviation_deg"])
    over = kpis["overshoot_deg"] / d0 if d0 else 0.0
    return max(ts / settle_max, kpis["peak_cart_excursion_m"] / cart_max, over)


def kpis_from_bag(path, topic=None, start=None):
    """:func:`recovery_kpis` of a recorded run (MCAP, see :mod:`ipb_msgs.bag`).

    Parameters
    ----------
    path : str
        The bag.
    topic : str, optional
        JointState topic (default ``/ipb/joint_states``, the measurement).
    start : float, optional
        Evaluation start [s after the first JointState]; default 0, the
        first sample (``ipb bringup`` holds the plant at its initial state
        until the graph listens, so that is the start of the experiment).

    Windows are chosen on the bag's log times (common to every topic); the
    KPI times use the JointState stamps.
    """
    from ipb_msgs import bag, contract
    from ipb_msgs.finite import finite_rows

    topic = topic or contract.JOINT_STATES
    data = bag.read_bag(path, [topic, contract.MOTOR_VOLTAGE])
    if not data.get(topic):
        raise KPIError(f"{path}: no messages on {topic} (topics: {', '.join(sorted(data)) or 'none'})")
    log_js = np.array([m[0] for m in data[topic]])
    t, pos, _ = bag.joint_state_arrays(data[topic], what=f"{path} {topic}")
    keep = finite_rows(t, pos, what=f"{path} {topic}")
    log_js, t, pos = log_js[keep], t[keep], pos[keep]
    volts = data.get(contract.MOTOR_VOLTAGE, [])
    log_u = np.array([m[0] for m in volts])
    u = np.array([m[1].data for m in volts], dtype=float)
    if u.size:
        keep = finite_rows(log_u, u, what=f"{path} {contract.MOTOR_VOLTAGE}", minimum=0)
        log_u, u = log_u[keep], u[keep]
    t_start = log_js[0] + (0.0 if start is None else float(start))
    keep = log_js >= t_start
    if keep.sum() < 2:
        raise KPIError(f"{path}: fewer than two JointStates after the start")
    order = np.argsort(t[keep], kind="stable")
    t, pos = t[keep][order], pos[keep][order]
    u_window = u[log_u >= t_start] if u.size else None
    out = recovery_kpis(t, pos[:, 1], pos[:, 0], None, u_window)
    out["topic"] = topic
    out["samples"] = int(t.size)
    return out
