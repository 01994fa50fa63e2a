"""The motor search: the 37D family, LQR weights tuned per candidate, cart-travel floors.

:func:`search_motors` walks :func:`ipb_control.feasibility.catalogue`
(cheapest supply first, from the thesis's 70:1 toward faster gearboxes,
then slower ones) and recommends the first candidate meeting the KPI
targets in the most of the cases (1, 3, 5, 10, 15 deg by default).  For
each candidate:

1. **Floor.**  For each case, hardest first,
   :func:`ipb_control.feasibility_bound.min_cart_travel` gives the least
   peak cart excursion any controller could achieve within the supply
   (linear model).  A case whose floor is beyond its cart target (0.10 m
   for 1-3 deg, 0.20 m for 5-15 deg), or in which no input within the
   supply catches the pendulum at all, is impossible on that motor and is
   not simulated.  A candidate that cannot beat the best so far even if it
   met every possible case is skipped.
2. **Tuning** (LQR, unless the user fixed ``Q``, ``R`` or ``K``): one weight
   set per motor, for all its cases, from the small grid of
   :func:`tuning_grid`, Bryson's rule ``Q = diag(1/x_max^2, 1/theta_max^2,
   0, 0)``, ``R = 1/u_max^2`` with ``u_max`` the candidate's supply,
   ``x_max`` in :data:`TUNING_X_MAX` and ``theta_max`` in
   :data:`TUNING_THETA_MAX` (16 sets; the first is the law's default
   shape).  Each set runs the nonlinear closed loop
   (:func:`ipb_control.closed_loop.run_closed_loop`: saturation, quantised
   encoders, the controller's envelope) on the possible cases, hardest
   first, stopping once it cannot beat the best set; the set meeting the
   most cases wins, ties going to the smallest worst KPI-to-target ratio
   (:func:`ipb_control.kpi.target_ratio`), i.e. the most margin.

A case counts as met only if it is met with the command applied at once
and with it :data:`ROBUST_DELAY` samples late (:data:`CASE_DELAYS`): the
multi-process graph adds transport and scheduling latency, and the 1 deg
case's 5 % settling band (0.05 deg, about 1.4 pendulum encoder counts) is
easily broken by a high-gain loop that chatters on the quantised angle once
the command comes late (on the 6.25:1 motor the highest-gain grid set
settles 1 deg in 0.51 s with no delay and never with 2 samples).
"""
import math
from dataclasses import dataclass, field

from .closed_loop import run_closed_loop
from .feasibility import (KPI_CASES_DEG, GEAR_RATIOS, SUPPLY_VOLTAGES, THESIS_RATIO, catalogue, evaluate_rig,
                          judge_run, scaled_motor_rig)
from .feasibility_bound import min_cart_travel
from .kpi import target_ratio, targets_for

#: Bryson ``x_max`` [m] tried for the cart position (0.1 m: the law's default).
TUNING_X_MAX = (0.1, 0.2, 0.05, 0.025)
#: Bryson ``theta_max`` [rad] tried for the angle (0.05 rad: the law's default).
TUNING_THETA_MAX = (0.05, 0.02, 0.01, 0.005)


#: Extra samples of command delay a tuned law must tolerate (2 = 4 ms at 500 Hz).
ROBUST_DELAY = 2
#: Command delays [samples] every case is simulated with.
CASE_DELAYS = (0, ROBUST_DELAY)


def lqr_weights(x_max, theta_max, u_max):
    """Bryson's-rule LQR parameters: ``Q = diag(1/x_max^2, 1/theta_max^2, 0, 0)``, ``R = 1/u_max^2``."""
    return {"Q": [1.0 / x_max ** 2, 1.0 / theta_max ** 2, 0.0, 0.0], "R": 1.0 / u_max ** 2}


def tuning_grid(voltage, x_max=TUNING_X_MAX, theta_max=TUNING_THETA_MAX):
    """The weight sets tried on a candidate with supply ``voltage`` [V], the default shape first."""
    return [lqr_weights(x, th, voltage) for x in x_max for th in theta_max]


def run_case(rig, controller, params, theta0_deg, duration=6.0, rate=500.0, delays=CASE_DELAYS):
    """One case in the nonlinear closed loop at each command delay of ``delays`` [samples].

    Returns a dict with ``targets_met`` (at every delay), ``reasons`` (of
    the first delay failing), ``kpis`` and ``peaks`` (of the worst delay),
    ``ratio`` (worst :func:`ipb_control.kpi.target_ratio`, inf if not met)
    and ``delays``.  Stops at the first delay that fails.
    """
    out = None
    for delay in delays:
        run = run_closed_loop(rig, controller, params, theta0_deg, duration, rate, command_delay=delay)
        peaks, kpis, _, _, ok, reasons = judge_run(rig, run, duration, rate)
        ratio = target_ratio(kpis) if ok else math.inf
        if out is None or ratio > out["ratio"] or (not ok and out["targets_met"]):
            out = {"theta0_deg": theta0_deg, "targets_met": ok, "reasons": reasons, "kpis": kpis,
                   "peaks": peaks, "ratio": ratio, "delay": delay}
        if not ok:
            break
    out["delays"] = tuple(delays)
    return out


@dataclass
class Tuning:
    """Outcome of :func:`tune_lqr`."""

    params: dict              #: the chosen law parameters
    met: int                  #: cases meeting every target
    worst_ratio: float        #: largest KPI-to-target ratio over the met cases (0 if none)
    results: list             #: :func:`run_case` results of the chosen set, by angle
    sets_tried: int


def tune_lqr(rig, cases, grid=None, base_params=None, controller="lqr", duration=6.0, rate=500.0,
             delays=CASE_DELAYS):
    """Pick the weight set of ``grid`` (default :func:`tuning_grid`) meeting the most ``cases``.

    See the module docstring for the order and the tie-break.
    """
    grid = tuning_grid(rig.voltage_limit) if grid is None else grid
    hardest_first = sorted(cases, key=abs, reverse=True)
    best = None
    for weights in grid:
        params = {**(base_params or {}), **weights}
        met, worst, results = 0, 0.0, []
        for i, theta0 in enumerate(hardest_first):
            res = run_case(rig, controller, params, theta0, duration, rate, delays)
            results.append(res)
            if res["targets_met"]:
                met, worst = met + 1, max(worst, res["ratio"])
            left = len(hardest_first) - i - 1
            if best is not None and (met + left < best.met or (met + left == best.met and worst >= best.worst_ratio)):
                break
        else:
            if best is None or (met, -worst) > (best.met, -best.worst_ratio):
                best = Tuning(params, met, worst, sorted(results, key=lambda r: abs(r["theta0_deg"])), 0)
    best.sets_tried = len(grid)
    return best


@dataclass
class SearchResult:
    """Outcome of :func:`search_motors`."""

    ratio: float
    voltage: float
    rig: object
    params: dict              #: the law parameters the recommendation was judged with
    results: list             #: :func:`ipb_control.feasibility.assess` per case with ``params``
    all_met: bool
    candidates: list = field(default_factory=list)  #: one dict per catalogue entry walked


def _fixes_gain(params):
    return bool({"Q", "R", "K"} & set(params or {}))


def search_motors(base, controller="lqr", params=None, ratios=GEAR_RATIOS, voltages=SUPPLY_VOLTAGES,
                  cases=KPI_CASES_DEG, duration=6.0, rate=500.0, tune=None, grid=None, floor_dt=0.005,
                  base_ratio=THESIS_RATIO, delays=CASE_DELAYS, log=None):
    """Walk the catalogue and recommend a motor (see the module docstring).

    Parameters
    ----------
    tune : bool, optional
        Tune the LQR weights per candidate; default: for ``lqr`` unless
        ``params`` fixes ``Q``, ``R`` or ``K``.
    grid : list of dict, optional
        Weight sets instead of :func:`tuning_grid` of each supply.
    floor_dt : float
        Input hold [s] of the cart-travel floor.
    base_ratio : float
        Gear ratio of ``base``'s own motor (the scaling's reference).
    delays : tuple of int
        Command delays [samples] each case must meet the targets with.
    log : callable, optional
        ``log(row)`` for every candidate walked: ``ratio``, ``voltage``,
        ``floors`` (theta0 -> floor [m] or None), ``possible`` (cases),
        ``skipped``, ``met``, ``params``, ``results`` (run_case dicts).

    Returns
    -------
    SearchResult
        The first candidate meeting the most cases; ``all_met`` when that
        is every case.
    """
    tune = (controller == "lqr" and not _fixes_gain(params)) if tune is None else bool(tune)
    best, rows = None, []
    for ratio, voltage in catalogue(ratios, voltages, base_ratio):
        rig = scaled_motor_rig(base, ratio, voltage, base_ratio)
        floors, possible = {}, list(cases)
        for theta0 in sorted(cases, key=abs, reverse=True):
            floors[theta0] = min_cart_travel(rig, theta0, dt=floor_dt).peak_cart_m
            if floors[theta0] is None or floors[theta0] > targets_for(theta0)[1]:
                possible.remove(theta0)
            if best is not None and len(possible) <= best[0]:
                break
        row = {"ratio": ratio, "voltage": voltage, "floors": floors, "possible": sorted(possible, key=abs),
               "skipped": best is not None and len(possible) <= best[0], "met": 0, "params": None, "results": []}
        if not row["skipped"] and possible:
            if tune:
                tuning = tune_lqr(rig, possible, grid or tuning_grid(voltage), params, controller, duration,
                                  rate, delays)
                chosen, results = tuning.params, tuning.results
            else:
                chosen = dict(params or {})
                results = [run_case(rig, controller, chosen, th, duration, rate, delays) for th in row["possible"]]
            row.update(met=sum(r["targets_met"] for r in results), params=chosen, results=results)
        rows.append(row)
        if log is not None:
            log(row)
        if not row["skipped"] and (best is None or row["met"] > best[0]):
            best = (row["met"], ratio, voltage, rig, row["params"] if row["params"] is not None else dict(params or {}))
        if best[0] == len(cases):
            break
    met, ratio, voltage, rig, chosen = best
    results = evaluate_rig(rig, controller, chosen, cases, duration, rate)
    return SearchResult(ratio, voltage, rig, chosen, results, met == len(cases), rows)
