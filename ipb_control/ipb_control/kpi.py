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

Chatter and effort (issue 22), over the window from the settling time to
the end of the record (the pendulum "at rest"), :func:`settled_effort_kpis`:

* **RMS voltage** ``sqrt(mean V^2)`` [V];
* **total variation per second** ``sum |V_k - V_{k-1}| / T`` [V/s] (a
  smooth command has little, a command jumping between sign extremes a lot);
* **sign changes per second** of the command (zero samples skipped) [1/s];
* **copper loss** ``mean V^2 / R_a`` [W], the armature's resistive loss if
  the current were ``V / R_a`` (no back-EMF: at rest an upper bound).
"""
import math

import numpy as np
from ipb_msgs.errors import IpbError


#: Keys of :func:`settled_effort_kpis`.
EFFORT_KEYS = ("rms_voltage_v", "voltage_tv_per_s", "sign_changes_per_s", "copper_loss_w", "window_s",
               "effort_window_start_s")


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


def effort_kpis(t, volts, resistance=None):
    """RMS, total variation per second, sign changes per second and copper loss of ``volts``.

    Parameters
    ----------
    t : array
        Command times [s] (non-decreasing).
    volts : array
        Commanded voltage [V].
    resistance : float, optional
        Armature resistance ``R_a`` [ohm] (the rig's ``actuator.resistance``);
        None leaves the copper loss out.

    Returns
    -------
    dict
        ``rms_voltage_v``, ``voltage_tv_per_s``, ``sign_changes_per_s``,
        ``copper_loss_w``, ``window_s``.  Rates are None for a window of zero length.
    """
    t, v = _clean(t, volts, "effort_kpis")
    span = float(t[-1] - t[0])
    nonzero = np.sign(v[v != 0])
    mean_sq = float(np.mean(v * v))
    out = {"rms_voltage_v": math.sqrt(mean_sq),
           "voltage_tv_per_s": float(np.sum(np.abs(np.diff(v)))) / span if span > 0 else None,
           "sign_changes_per_s": float(np.count_nonzero(nonzero[1:] != nonzero[:-1])) / span if span > 0 else None,
           "copper_loss_w": None, "window_s": span}
    if resistance is not None:
        if not (resistance > 0 and math.isfinite(resistance)):
            raise KPIError(f"resistance must be a positive number of ohms, got {resistance!r}")
        out["copper_loss_w"] = mean_sq / float(resistance)
    return out


def settled_effort_kpis(t, volts, x, theta, resistance=None, band=0.05, t_volts=None):
    """:func:`effort_kpis` over the window after settling (see the module docstring).

    Parameters
    ----------
    t : array
        Sample times [s] of ``x`` and ``theta`` (and of ``volts`` unless ``t_volts``).
    volts : array
        Commanded voltage [V].
    x, theta : array
        Cart position [m], pendulum angle [rad] (pi upright).
    resistance : float, optional
        Armature resistance [ohm] for the copper loss.
    band : float
        Settling band as a fraction of the initial deviation.
    t_volts : array, optional
        Times [s] of ``volts`` when they differ from ``t``.

    Returns
    -------
    dict
        :func:`effort_kpis` keys plus ``effort_window_start_s`` (settling
        time after ``t[0]``); all None when the pendulum fell, never settled,
        or fewer than two commands fall in the window.
    """
    k = recovery_kpis(t, theta, x, band=band)
    none = dict.fromkeys(EFFORT_KEYS)
    ts = k["settling_time_s"]
    if ts is None:
        return none
    t = np.asarray(t, dtype=float).reshape(-1)
    tv = t if t_volts is None else np.asarray(t_volts, dtype=float).reshape(-1)
    v = np.asarray(volts, dtype=float).reshape(-1)
    if tv.shape != v.shape:
        raise KPIError("settled_effort_kpis: volts and their times differ in length")
    keep = (tv >= t[0] + ts) & np.isfinite(v)
    if np.count_nonzero(keep) < 2:
        return none
    out = effort_kpis(tv[keep], v[keep], resistance)
    out["effort_window_start_s"] = float(ts)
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


def recorded_resistance(status_messages):
    """Armature resistance [ohm] of the rig in the newest law record on ``/ipb/control/status``, or None."""
    import json

    for _, msg in reversed(status_messages or []):
        try:
            act = (json.loads(msg.data).get("law") or {}).get("rig", {}).get("actuator") or {}
        except (ValueError, AttributeError):
            continue
        if act.get("resistance"):
            return float(act["resistance"])
    return None


def kpis_from_bag(path, topic=None, start=None, resistance=None):
    """:func:`recovery_kpis` and :func:`settled_effort_kpis` of a recorded run (MCAP, :mod:`ipb_msgs.bag`).

    Parameters
    ----------
    path : str
        The bag.
    topic : str, optional
        JointState topic (default ``/ipb/joint_states``, the measurement).
    start : float, optional
        Evaluation start [s after the first JointState]; default: the last
        sample of the held initial state (``ipb bringup`` holds the plant at
        its initial state until the graph listens; on ``hil`` the bench
        streams that held state for the seconds the controller takes to
        start), which is the first sample when the state moves at once.
    resistance : float, optional
        Armature resistance [ohm] for the copper loss; default: the rig in
        the controller's law record (``/ipb/control/status``), if recorded.

    Windows are chosen on the bag's log times (common to every topic); the
    KPI times use the JointState stamps.
    """
    from ipb_msgs import bag, contract
    from ipb_msgs.finite import finite_rows

    topic = topic or contract.JOINT_STATES
    data = bag.read_bag(path, [topic, contract.MOTOR_VOLTAGE, contract.CONTROL_STATUS])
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
    if start is not None:
        t_start = log_js[0] + float(start)
    else:  # the last sample of the held initial state (a bench streams it while the controller starts)
        moved = np.nonzero(np.any(pos != pos[0], axis=1))[0]
        t_start = log_js[moved[0] - 1] if moved.size else log_js[0]
    keep = log_js >= t_start
    if keep.sum() < 2:
        raise KPIError(f"{path}: fewer than two JointStates after the start")
    order = np.argsort(t[keep], kind="stable")
    t, pos = t[keep][order], pos[keep][order]
    u_window = u[log_u >= t_start] if u.size else None
    out = recovery_kpis(t, pos[:, 1], pos[:, 0], None, u_window)
    if resistance is None:
        resistance = recorded_resistance(data.get(contract.CONTROL_STATUS))
    out["resistance_ohm"] = resistance
    if u_window is not None and u_window.size >= 2:
        # the commands' log times on the JointState stamps' clock (they differ under sim time)
        log_sorted = np.sort(log_js[keep])
        t_u = np.interp(log_u[log_u >= t_start], log_sorted, np.sort(t))
        out.update(settled_effort_kpis(t, u_window, pos[:, 0], pos[:, 1], resistance, t_volts=t_u))
    else:
        out.update(dict.fromkeys(EFFORT_KEYS))
    out["topic"] = topic
    out["samples"] = int(t.size)
    return out
