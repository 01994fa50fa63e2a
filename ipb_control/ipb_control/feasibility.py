"""Can a rig's motor stabilise the pendulum?  Peaks versus limits, and a motor search.

This automates the thesis's section 3.6 question.  :func:`assess` simulates
the closed loop (:mod:`ipb_control.closed_loop`) and reports the peak
voltage demanded by the law and applied, armature current, belt force,
motor torque and cart speed against the rig's limits, and whether the
pendulum was stabilised.  :func:`search_motors` walks a catalogue of the
thesis motor's family (Pololu 37D, 12 V) at other gear ratios and supply
voltages and returns the first that meets the KPI targets of
:func:`ipb_control.kpi.meets_targets`.

Motor scaling
-------------
The thesis identified the 70:1 motor at its output shaft (table 3.4:
Kt = Kb = 0.7007, Jm = 0.011355 kg m^2, Dm = 7.4356e-3 N m s/rad; table 3.2:
R = 4.5562 ohm).  Through an ideal gearbox of ratio N the output-shaft
constants scale as ``Kt, Kb ~ N`` and ``Jm, Dm ~ N^2`` (the rotor's inertia
and viscous loss, seen through the gears), while R is the same winding.
Gearbox efficiency and the gearbox's own inertia are neglected.  Supplies
above 12 V overdrive the 12 V winding (the VNH5019 driver allows up to 24 V).
"""
import math

import numpy as np

from . import envelope as env
from .closed_loop import run_closed_loop
from .kpi import meets_targets, recovery_kpis

#: VNH5019 continuous output current [A] (ST datasheet; Pololu dual VNH5019 shield: 12 A continuous).
DRIVER_CURRENT_LIMIT = 12.0
#: VNH5019 maximum operating supply [V] (datasheet: 5.5-24 V).
DRIVER_VOLTAGE_LIMIT = 24.0
#: Gear ratios of the Pololu 37D metal gearmotor family (pololu.com, 37D product line).
GEAR_RATIOS = (150.0, 131.0, 100.0, 70.0, 50.0, 30.0, 19.0, 10.0, 6.3, 4.4)
#: Ratio of the thesis motor (table 4.1).
THESIS_RATIO = 70.0
#: Supply voltages tried, cheapest first [V].
SUPPLY_VOLTAGES = (12.0, 18.0, 24.0)
#: Initial deviations [deg] of the KPI cases (thesis section 2.6.2 ranges 1-3 and 5-15 deg).
KPI_CASES_DEG = (1.0, 3.0, 5.0, 10.0, 15.0)


class FeasibilityError(ValueError):
    """The rig cannot be assessed (no DC motor, bad arguments)."""


def _motor(rig):
    act = rig.actuator
    if act is None or act["type"] != "dc_motor":
        raise FeasibilityError(f"rig {rig.name}: feasibility needs a dc_motor actuator")
    return act


def motor_limits(rig):
    """Limits of the rig's drive at its supply voltage.

    Returns a dict: ``voltage_v`` (supply), ``current_a`` (driver continuous
    rating), ``stall_current_a`` (V / R), ``torque_nm`` (stall torque
    Kt V / R at the output shaft), ``force_n`` (stall belt force, torque / r),
    ``speed_mps`` (no-load cart speed ``r Kt V / (Kt Kb + R Dm)``).
    """
    act = _motor(rig)
    v, kt, kb, res, dm, r = (act["voltage_limit"], act["torque_constant"], act["back_emf_constant"],
                             act["resistance"], act["damping"], act["pulley_radius"])
    torque = kt * v / res
    return {"voltage_v": v, "current_a": DRIVER_CURRENT_LIMIT, "stall_current_a": v / res,
            "torque_nm": torque, "force_n": torque / r,
            "speed_mps": r * kt * v / (kt * kb + res * dm)}


def drive_signals(rig, u, x_dot):
    """Armature current [A], output torque Kt I [N m] and belt force [N] for voltages ``u``."""
    act = _motor(rig)
    kt, kb, res, dm, r = (act["torque_constant"], act["back_emf_constant"], act["resistance"],
                          act["damping"], act["pulley_radius"])
    omega = np.asarray(x_dot) / r
    current = (np.asarray(u) - kb * omega) / res
    torque = kt * current
    return current, torque, (torque - dm * omega) / r


def _peaks(rig, run):
    current, torque, force = drive_signals(rig, run.u, run.state[:, 2])
    active = np.array([r in (env.OK, env.SATURATED) for r in run.reasons])
    demanded = np.abs(run.u_law[active]) if active.any() else np.array([0.0])
    return {"demanded_voltage_v": float(np.nanmax(demanded)),
            "voltage_v": float(np.max(np.abs(run.u))),
            "current_a": float(np.max(np.abs(current))),
            "torque_nm": float(np.max(np.abs(torque))),
            "force_n": float(np.max(np.abs(force))),
            "speed_mps": float(np.max(np.abs(run.state[:, 2]))),
            "saturated_fraction": float(np.mean([r == env.SATURATED for r in run.reasons]))}


#: Supply [V] standing in for "no voltage limit" in the required-effort run.
UNLIMITED_VOLTAGE = 1.0e4


def assess(rig, controller="lqr", params=None, theta0_deg=5.0, duration=6.0, rate=500.0):
    """Simulate one recovery and report peaks, limits and KPIs (see module docstring).

    Returns a dict with ``peaks`` (``demanded_voltage_v`` while the law was
    active, ``voltage_v``, ``current_a``, ``torque_nm``, ``force_n``,
    ``speed_mps``, ``saturated_fraction``), ``required`` (the same peaks
    with the supply unlimited: the effort the law needs, the thesis's
    table 3.13 question), ``limits`` (:func:`motor_limits`), ``kpis``
    (:func:`ipb_control.kpi.recovery_kpis`), ``stabilised``, ``trip`` (a
    latched envelope trip or None), ``targets_met`` and ``reasons``.
    """
    limits = motor_limits(rig)
    run = run_closed_loop(rig, controller, params, theta0_deg, duration, rate)
    peaks = _peaks(rig, run)
    free = rig.with_overrides({"actuator.voltage_limit": UNLIMITED_VOLTAGE})
    required = _peaks(free, run_closed_loop(free, controller, params, theta0_deg, duration, rate))
    kpis = recovery_kpis(run.t, run.state[:, 1], run.state[:, 0], run.t, run.u)
    trip = next((r for r in run.reasons if r in env.LATCHING), None)
    final_dev = abs(math.degrees(math.remainder(run.state[-1, 1] - math.pi, 2 * math.pi)))
    stabilised = (not kpis["fallen"]) and trip is None and final_dev < 1.0 \
        and run.t[-1] >= duration - 1.5 / rate
    ok, reasons = meets_targets(kpis)
    if trip is not None:
        ok, reasons = False, reasons + [f"safety trip {trip}"]
    if peaks["current_a"] > limits["current_a"]:
        ok, reasons = False, reasons + [f"current {peaks['current_a']:.1f} A > {limits['current_a']:g} A"]
    return {"rig": rig.name, "controller": controller, "theta0_deg": theta0_deg, "law": run.law,
            "peaks": peaks, "required": required, "limits": limits, "kpis": kpis,
            "stabilised": bool(stabilised), "trip": trip,
            "targets_met": bool(ok and stabilised), "reasons": reasons}


def scaled_motor_rig(base, ratio, voltage, base_ratio=THESIS_RATIO):
    """``base`` rig with its motor at gear ratio ``ratio`` and supply ``voltage`` [V]."""
    act = _motor(base)
    if not (ratio > 0 and 0 < voltage <= DRIVER_VOLTAGE_LIMIT):
        raise FeasibilityError(f"ratio must be > 0 and voltage in (0, {DRIVER_VOLTAGE_LIMIT:g}] V")
    n = ratio / base_ratio
    return base.with_overrides({
        "name": f"37D_{ratio:g}to1_{voltage:g}V",
        "actuator.torque_constant": act["torque_constant"] * n,
        "actuator.back_emf_constant": act["back_emf_constant"] * n,
        "actuator.inertia": act["inertia"] * n * n,
        "actuator.damping": act["damping"] * n * n,
        "actuator.voltage_limit": float(voltage),
    })


def catalogue(ratios=GEAR_RATIOS, voltages=SUPPLY_VOLTAGES, base_ratio=THESIS_RATIO):
    """Search order: cheapest supply first, then from the thesis ratio down (faster) then up."""
    down = sorted((r for r in ratios if r <= base_ratio), reverse=True)
    up = sorted(r for r in ratios if r > base_ratio)
    return [(r, v) for v in voltages for r in down + up]


def evaluate_rig(rig, controller="lqr", params=None, cases=KPI_CASES_DEG, duration=6.0, rate=500.0):
    """``[assess(...) for each case]`` on one rig."""
    return [assess(rig, controller, params, theta0, duration, rate) for theta0 in cases]


def search_motors(base, controller="lqr", params=None, ratios=GEAR_RATIOS, voltages=SUPPLY_VOLTAGES,
                  cases=KPI_CASES_DEG, duration=6.0, rate=500.0, log=None):
    """Walk :func:`catalogue` and pick a motor.

    Returns ``(ratio, voltage, rig, results, all_met)``: the first candidate
    meeting the targets in every case, or, when none does, the first of
    those meeting the most cases (``all_met`` False).  ``log(ratio, voltage,
    results)`` is called for every candidate tried.
    """
    best = None
    for ratio, voltage in catalogue(ratios, voltages):
        rig = scaled_motor_rig(base, ratio, voltage)
        results = evaluate_rig(rig, controller, params, cases, duration, rate)
        if log is not None:
            log(ratio, voltage, results)
        met = sum(r["targets_met"] for r in results)
        if met == len(cases):
            return ratio, voltage, rig, results, True
        if best is None or met > best[0]:
            best = (met, ratio, voltage, rig, results)
    return best[1], best[2], best[3], best[4], False
