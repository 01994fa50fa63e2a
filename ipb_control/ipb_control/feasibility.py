"""Can a rig's motor stabilise the pendulum?  Peaks versus limits, and a motor search.

This automates the thesis's section 3.6 question.  :func:`assess` simulates
the closed loop (:mod:`ipb_control.closed_loop`) and reports the peak
voltage demanded by the law and applied, armature current, belt force,
motor torque, cart speed and cart-encoder edge rate against the rig's
limits, and whether the pendulum was stabilised.  :func:`catalogue` and
:func:`scaled_motor_rig` describe the thesis motor's family (Pololu 37D,
12 V winding) at its other gear ratios and supply voltages up to the
driver's 24 V; :mod:`ipb_control.feasibility_search` walks it, tuning the
LQR per candidate, and :mod:`ipb_control.feasibility_bound` gives the cart
travel no controller can beat.

Motor scaling
-------------
The thesis identified the 70:1 motor at its output shaft (table 3.4:
Kt = Kb = 0.7007, Jm = 0.011355 kg m^2, Dm = 7.4356e-3 N m s/rad; table 3.2:
R = 4.5562 ohm).  Through an ideal gearbox of ratio N the output-shaft
constants scale as ``Kt, Kb ~ N`` and ``Jm, Dm ~ N^2`` (the rotor's inertia
and viscous loss, seen through the gears), while R is the same winding.
Gearbox efficiency and the gearbox's own inertia are neglected.  Supplies
above 12 V overdrive the 12 V winding (the VNH5019 driver allows up to 24 V).
Seen from the cart only ``N / r`` matters (force ``Kt / r``, reflected
inertia ``Jm / r^2``), so a different pulley radius ``r`` is the same as a
different ratio.
"""
import math

import numpy as np

from . import envelope as env
from .closed_loop import run_closed_loop
from .kpi import meets_targets, recovery_kpis
from ipb_msgs.errors import IpbError

#: VNH5019 continuous output current [A] (ST datasheet; Pololu dual VNH5019 shield: 12 A continuous).
DRIVER_CURRENT_LIMIT = 12.0
#: VNH5019 maximum operating supply [V] (datasheet: 5.5-24 V).
DRIVER_VOLTAGE_LIMIT = 24.0
#: Exact gear ratios of the Pololu 37D metal gearmotor family, 12 V versions: the datasheet the
#: thesis cites as [17] ("37D Metal Gearmotors", rev 1.2, performance summary: no gearbox (1:1),
#: 6.25 (sold as 6.3:1), 10, 18.75 (19:1), 30, 50, 70, 102.08 (100:1), 131.25 (131:1), 150).  The
#: thesis itself names only its 70:1 (tables 3.1, 4.1).  There is no 4.4:1 37D gearbox.
GEAR_RATIOS = (1.0, 6.25, 10.0, 18.75, 30.0, 50.0, 70.0, 102.08, 131.25, 150.0)
#: Ratio of the thesis motor (table 4.1).
THESIS_RATIO = 70.0
#: Supply voltages tried, cheapest first [V].
SUPPLY_VOLTAGES = (12.0, 18.0, 24.0)
#: Initial deviations [deg] of the KPI cases (thesis section 2.6.2 ranges 1-3 and 5-15 deg).
KPI_CASES_DEG = (1.0, 3.0, 5.0, 10.0, 15.0)
#: Edges/s the DAQ firmware counts exactly with its 1 kHz stream intact (simavr measurement,
#: firmware/PROTOCOL.md "Encoder ISR"); both encoders share the budget.
FIRMWARE_EDGE_RATE = 50_000.0


class FeasibilityError(IpbError, ValueError):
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
    ``speed_mps`` (no-load cart speed ``r Kt V / (Kt Kb + R Dm)``),
    ``encoder_speed_mps`` (cart speed at which the cart encoder makes
    :data:`FIRMWARE_EDGE_RATE` edges/s).
    """
    act = _motor(rig)
    v, kt, kb, res, dm, r = (act["voltage_limit"], act["torque_constant"], act["back_emf_constant"],
                             act["resistance"], act["damping"], act["pulley_radius"])
    torque = kt * v / res
    return {"voltage_v": v, "current_a": DRIVER_CURRENT_LIMIT, "stall_current_a": v / res,
            "torque_nm": torque, "force_n": torque / r,
            "speed_mps": r * kt * v / (kt * kb + res * dm),
            "encoder_speed_mps": encoder_speed_limit(rig)}


def encoder_speed_limit(rig, edge_rate=FIRMWARE_EDGE_RATE):
    """Cart speed [m/s] at which the cart encoder makes ``edge_rate`` edges/s (x4 decoding)."""
    return edge_rate * 2 * math.pi * rig.cart_pulley_radius / rig.encoders["counts_per_rev"]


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
    speed = float(np.max(np.abs(run.state[:, 2])))
    return {"demanded_voltage_v": float(np.nanmax(demanded)),
            "voltage_v": float(np.max(np.abs(run.u))),
            "current_a": float(np.max(np.abs(current))),
            "torque_nm": float(np.max(np.abs(torque))),
            "force_n": float(np.max(np.abs(force))),
            "speed_mps": speed,
            "cart_encoder_edges_per_s": speed * FIRMWARE_EDGE_RATE / encoder_speed_limit(rig),
            "saturated_fraction": float(np.mean([r == env.SATURATED for r in run.reasons]))}


#: Supply [V] standing in for "no voltage limit" in the required-effort run.
UNLIMITED_VOLTAGE = 1.0e4


def judge_run(rig, run, duration, rate):
    """Verdict on one closed-loop run: ``(peaks, kpis, stabilised, trip, targets_met, reasons)``.

    Targets: :func:`ipb_control.kpi.meets_targets`, no latched safety trip,
    peak current within the driver's continuous rating, and stabilised
    (not fallen, within 1 deg of upright at the end of a full-length run).
    """
    peaks = _peaks(rig, run)
    kpis = recovery_kpis(run.t, run.state[:, 1], run.state[:, 0], run.t, run.u)
    trip = next((r for r in run.reasons if r in env.LATCHING), None)
    final_dev = abs(math.degrees(math.remainder(run.state[-1, 1] - math.pi, 2 * math.pi)))
    stabilised = (not kpis["fallen"]) and trip is None and final_dev < 1.0 \
        and run.t[-1] >= duration - 1.5 / rate
    ok, reasons = meets_targets(kpis)
    if trip is not None:
        ok, reasons = False, reasons + [f"safety trip {trip}"]
    if peaks["current_a"] > DRIVER_CURRENT_LIMIT:
        ok, reasons = False, reasons + [f"current {peaks['current_a']:.1f} A > {DRIVER_CURRENT_LIMIT:g} A"]
    if not stabilised and not reasons:
        reasons = ["not stabilised"]
    return peaks, kpis, bool(stabilised), trip, bool(ok and stabilised), reasons


def assess(rig, controller="lqr", params=None, theta0_deg=5.0, duration=6.0, rate=500.0):
    """Simulate one recovery and report peaks, limits and KPIs (see module docstring).

    Returns a dict with ``peaks`` (``demanded_voltage_v`` while the law was
    active, ``voltage_v``, ``current_a``, ``torque_nm``, ``force_n``,
    ``speed_mps``, ``cart_encoder_edges_per_s``, ``saturated_fraction``),
    ``required`` (the same peaks with the supply unlimited: the effort the
    law needs, the thesis's table 3.13 question), ``limits``
    (:func:`motor_limits`), ``kpis`` (:func:`ipb_control.kpi.recovery_kpis`),
    ``stabilised``, ``trip`` (a latched envelope trip or None),
    ``targets_met`` and ``reasons`` (:func:`judge_run`).
    """
    limits = motor_limits(rig)
    run = run_closed_loop(rig, controller, params, theta0_deg, duration, rate)
    peaks, kpis, stabilised, trip, ok, reasons = judge_run(rig, run, duration, rate)
    free = rig.with_overrides({"actuator.voltage_limit": UNLIMITED_VOLTAGE})
    required = _peaks(free, run_closed_loop(free, controller, params, theta0_deg, duration, rate))
    return {"rig": rig.name, "controller": controller, "theta0_deg": theta0_deg, "law": run.law,
            "params": dict(params or {}), "peaks": peaks, "required": required, "limits": limits,
            "kpis": kpis, "stabilised": stabilised, "trip": trip, "targets_met": ok, "reasons": reasons}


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
