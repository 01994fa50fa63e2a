"""Can the rig's motor stabilise the pendulum? Peaks vs limits, and a motor search.

``ipb feasibility --rig thesis --controller lqr --theta0 5`` simulates the
closed loop (simulated bench + the controller node's logic) and prints the
peak voltage demanded and applied, current, torque, belt force, cart speed
and cart-encoder edge rate against the rig's limits, the KPIs and whether
it stabilised, and the least cart travel any controller needs from that
lean within the supply (``--no-floor`` skips it).  ``--search`` walks the
37D motor family (gear ratios, 12-24 V supplies), tunes the LQR weights
per candidate, and recommends the first motor meeting the KPI targets in
the most cases.
"""
import json

from ipb_msgs.arguments import number
from ipb_msgs.errors import UsageError
from ipb_msgs.outputs import Outputs

#: Longest simulated run accepted [s] (the default is 6 s; every cycle's trace is kept in memory).
MAX_DURATION_S = 600.0


def add_arguments(parser):
    parser.add_argument("--rig", default="thesis", help="rig preset or YAML path (default thesis)")
    parser.add_argument("--controller", default="lqr", help="control law (default lqr)")
    parser.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                        help="controller parameter (YAML value), repeatable, e.g. R=0.01")
    parser.add_argument("--theta0", type=number(-180, 180), default=5.0,
                        help="initial deviation from upright [deg]")
    parser.add_argument("--duration", type=number(0, MAX_DURATION_S, low_open=True), default=6.0,
                        help="simulated time [s] (default 6)")
    parser.add_argument("--rate", type=number(0, 20_000, low_open=True), default=500.0,
                        help="control rate [Hz] (default 500)")
    parser.add_argument("--search", action="store_true",
                        help="search the motor catalogue for the first motor meeting the KPI targets")
    parser.add_argument("--write-rig", metavar="PATH", help="with --search: save the recommended rig YAML")
    parser.add_argument("--base-ratio", type=number(0, 10_000, low_open=True), default=70.0,
                        help="with --search: gear ratio of the rig's own motor, scaled from (default 70)")
    parser.add_argument("--no-tune", action="store_true",
                        help="with --search: judge every motor with the given/default law parameters")
    parser.add_argument("--no-floor", action="store_true",
                        help="skip the cart-travel floor (linear programme) of the single assessment")
    parser.add_argument("--json", metavar="OUT", help="also write the results as JSON")


def _params(pairs):
    import yaml

    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise UsageError(f"--param {pair!r}: expected KEY=VALUE")
        try:
            out[key.strip()] = yaml.safe_load(value)
        except yaml.YAMLError as exc:
            raise UsageError(f"--param {pair!r}: not a YAML value ({exc.problem})") from None
    return out


def format_assessment(res):
    """Human-readable lines for one :func:`ipb_control.feasibility.assess` result."""
    p, req, lim, k = res["peaks"], res["required"], res["limits"], res["kpis"]
    rows = [("voltage [V]", "voltage_v", "voltage_v"), ("current [A]", "current_a", "current_a"),
            ("torque, output shaft [N m]", "torque_nm", "torque_nm"),
            ("belt force [N]", "force_n", "force_n"), ("cart speed [m/s]", "speed_mps", "speed_mps"),
            ("cart speed, encoder [m/s]", "speed_mps", "encoder_speed_mps")]
    lines = [f"rig {res['rig']}, controller {res['controller']}, theta0 {res['theta0_deg']:g} deg",
             f"  law: {res['law']}",
             f"  {'quantity':28s} {'simulated':>10s} {'unlimited':>10s} {'limit':>10s}"]
    for name, key, lim_key in rows:
        # 1 % slack: plugging (reversing against the back-EMF) legitimately passes stall values.
        flag = "  asks > limit" if req[key] > lim[lim_key] * 1.01 else ""
        lines.append(f"  {name:28s} {p[key]:10.4g} {req[key]:10.4g} {lim[lim_key]:10.4g}{flag}")
    lines.append(f"  (simulated: with the rig's {lim['voltage_v']:g} V supply, the law demanding up to "
                 f"{p['demanded_voltage_v']:.4g} V; unlimited: the same law with no supply limit, the "
                 f"effort the linear design asks for; above the limit the loop relies on saturation, "
                 f"which the verdict below judges)")
    lines.append(f"  saturated {100 * p['saturated_fraction']:.1f} % of the cycles; "
                 f"stall current at the supply {lim['stall_current_a']:.2f} A; cart encoder "
                 f"{p['cart_encoder_edges_per_s']:.0f} edges/s at the peak speed (the firmware counts "
                 f"exactly up to {lim['encoder_speed_mps']:.3g} m/s)")

    def fmt(v, unit):
        return "n/a" if v is None else f"{v:.3f} {unit}"
    if k["fallen"]:
        lines.append(f"  KPIs: the pendulum fell (beyond 30 deg); cart {k['peak_cart_excursion_m']:.3f} m")
    else:
        lines.append(f"  KPIs: rise {fmt(k['rise_time_s'], 's')}, settling {fmt(k['settling_time_s'], 's')}, "
                     f"overshoot {k['overshoot_deg']:.2f} deg, cart {k['peak_cart_excursion_m']:.3f} m")
    verdict = "STABILISED" if res["stabilised"] else "NOT stabilised"
    if res["trip"]:
        verdict += f" (safety trip: {res['trip']})"
    lines.append(f"  {verdict}; targets {'met' if res['targets_met'] else 'not met: ' + '; '.join(res['reasons'])}")
    return lines


def format_candidate(row):
    """One line for a catalogue entry walked by the search."""
    floors = ", ".join(f"{th:g} deg {'none' if f is None else f'{f:.3f} m'}"
                       for th, f in sorted(row["floors"].items()))
    head = f"  {row['ratio']:6g}:1 at {row['voltage']:4g} V  floors {floors}"
    if row["skipped"]:
        return head + f"; at most {len(row['possible'])} case(s) possible: skipped"
    line = head + f"; met {row['met']}/{len(row['possible'])} possible"
    if row["params"]:
        line += f" with {_law_params_text(row['params'])}"
    return line


def _law_params_text(params):
    return ", ".join(f"{k}={[float(f'{q:.4g}') for q in v] if isinstance(v, (list, tuple)) else f'{v:.4g}' if isinstance(v, float) else v}"
                     for k, v in sorted(params.items()))


def _least_floors(candidates):
    """``(theta0, least floor or None, ratio, voltage)`` for each case whose floor every candidate computed."""
    out = []
    common = set.intersection(*(set(row["floors"]) for row in candidates)) if candidates else set()
    for theta0 in sorted(common):
        found = [(row["floors"][theta0], row["ratio"], row["voltage"]) for row in candidates
                 if row["floors"][theta0] is not None]
        out.append((theta0, *min(found)) if found else (theta0, None, None, None))
    return out


def _search(rig, args, params, write_rig=None):
    from . import feasibility_search as fs
    from .kpi import targets_for

    print("\nmotor search (37D family; Kt, Kb ~ N, Jm, Dm ~ N^2 from the 70:1 values; floors: least "
          "cart travel any controller needs, linear model):", flush=True)
    result = fs.search_motors(rig, args.controller, params, duration=args.duration, rate=args.rate,
                              tune=False if args.no_tune else None, base_ratio=args.base_ratio,
                              log=lambda row: print(format_candidate(row), flush=True))
    for theta0, floor, ratio, volts in _least_floors(result.candidates):
        target = targets_for(theta0)[1]
        print(f"  {theta0:g} deg: least cart travel any controller needs on the catalogue "
              + ("none: no candidate catches it" if floor is None else
                 f"{floor:.3f} m ({ratio:g}:1 at {volts:g} V), target {target:g} m"
                 + (": impossible for every candidate" if floor > target else "")))
    how = "meets every target" if result.all_met else "meets the most targets (none meets all)"
    print(f"recommended: {result.ratio:g}:1 at {result.voltage:g} V ({how}); "
          f"law parameters {_law_params_text(result.params) or 'defaults'}")
    for res in result.results:
        k = res["kpis"]
        settle = "never" if k["settling_time_s"] is None else f"{k['settling_time_s']:.2f} s"
        print(f"  {res['theta0_deg']:4g} deg: cart {k['peak_cart_excursion_m']:.3f} m, settling {settle}, "
              f"overshoot {k['overshoot_deg']:.2f} deg, peak speed {res['peaks']['speed_mps']:.3f} m/s, "
              f"{'met' if res['targets_met'] else 'not met: ' + '; '.join(res['reasons'])}")
    if write_rig:
        result.rig.save(write_rig, header=f"ipb feasibility --search: {result.ratio:g}:1 at {result.voltage:g} V"
                        f"\nlaw parameters: {_law_params_text(result.params) or 'defaults'}")
    rows = [{k: v for k, v in row.items() if k != "results"} for row in result.candidates]
    return {"ratio": result.ratio, "voltage": result.voltage, "all_targets_met": result.all_met,
            "params": result.params, "rig": result.rig.to_dict(), "cases": result.results, "candidates": rows}


def main(args):
    from ipb_msgs.rig import load_rig

    params = _params(args.param)
    if args.write_rig and not args.search:
        raise UsageError("--write-rig needs --search")
    with Outputs(inputs=[args.rig], json=args.json, write_rig=args.write_rig) as outs:
        report = _assess(args, params, load_rig(args.rig), outs)
        if outs.json:
            with open(outs.json, "w") as fh:
                json.dump(report, fh, indent=2, default=float)
    return 0


def _assess(args, params, rig, outs):
    """The assessment (and search) report; a searched rig goes to ``outs.write_rig``."""
    from . import feasibility as fz
    from .feasibility_bound import min_cart_travel

    if args.duration * args.rate > MAX_DURATION_S * 500:
        raise UsageError(f"--duration {args.duration:g} s at --rate {args.rate:g} Hz is "
                         f"{args.duration * args.rate:.3g} cycles; at most {MAX_DURATION_S * 500:.0f}")
    report = {"assessment": fz.assess(rig, args.controller, params, args.theta0,
                                      args.duration, args.rate)}
    print("\n".join(format_assessment(report["assessment"])))
    if not args.no_floor and rig.actuator is not None and rig.actuator["type"] == "dc_motor":
        floor = min_cart_travel(rig, args.theta0)
        report["floor"] = {"peak_cart_m": floor.peak_cart_m, "peak_speed_mps": floor.peak_speed_mps}
        print("  floor: " + ("no input within the supply catches the pendulum from this lean"
                             if floor.peak_cart_m is None else
                             f"any controller needs >= {floor.peak_cart_m:.4f} m of cart travel "
                             f"(linear model, |V| <= {floor.voltage_v:g} V)"))
    if args.search:
        report["search"] = _search(rig, args, params, outs.write_rig)
    return report
