"""Can the rig's motor stabilise the pendulum? Peaks vs limits, and a motor search.

``ipb feasibility --rig thesis --controller lqr --theta0 5`` simulates the
closed loop (simulated bench + the controller node's logic) and prints the
peak voltage demanded and applied, current, torque, belt force and cart
speed against the rig's limits, the KPIs and whether it stabilised.
``--search`` walks the 37D motor family (gear ratios, 12-24 V supplies) and
recommends the first motor meeting the KPI targets.
"""
import json
import sys

PROG = "ipb feasibility"


def add_arguments(parser):
    parser.add_argument("--rig", default="thesis", help="rig preset or YAML path (default thesis)")
    parser.add_argument("--controller", default="lqr", help="control law (default lqr)")
    parser.add_argument("--param", action="append", default=[], metavar="KEY=VALUE",
                        help="controller parameter (YAML value), repeatable, e.g. R=0.01")
    parser.add_argument("--theta0", type=float, default=5.0, help="initial deviation from upright [deg]")
    parser.add_argument("--duration", type=float, default=6.0, help="simulated time [s] (default 6)")
    parser.add_argument("--rate", type=float, default=500.0, help="control rate [Hz] (default 500)")
    parser.add_argument("--search", action="store_true",
                        help="search the motor catalogue for the first motor meeting the KPI targets")
    parser.add_argument("--write-rig", metavar="PATH", help="with --search: save the recommended rig YAML")
    parser.add_argument("--json", metavar="OUT", help="also write the results as JSON")


def _fail(message):
    print(f"{PROG}: error: {message}", file=sys.stderr)
    return 2


def _params(pairs):
    import yaml

    out = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        if not sep or not key:
            raise ValueError(f"--param {pair!r}: expected KEY=VALUE")
        out[key.strip()] = yaml.safe_load(value)
    return out


def format_assessment(res):
    """Human-readable lines for one :func:`ipb_control.feasibility.assess` result."""
    p, req, lim, k = res["peaks"], res["required"], res["limits"], res["kpis"]
    rows = [("voltage [V]", "voltage_v", "voltage_v"), ("current [A]", "current_a", "current_a"),
            ("torque, output shaft [N m]", "torque_nm", "torque_nm"),
            ("belt force [N]", "force_n", "force_n"), ("cart speed [m/s]", "speed_mps", "speed_mps")]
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
                 f"stall current at the supply {lim['stall_current_a']:.2f} A")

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


def main(args):
    from ipb_sim.rig import RigError, load_rig

    from . import feasibility as fz
    from .plugin import ControllerError

    try:
        params = _params(args.param)
        rig = load_rig(args.rig)
        if args.duration <= 0 or args.rate <= 0:
            raise ValueError("--duration and --rate must be positive")
        if args.write_rig and not args.search:
            raise ValueError("--write-rig needs --search")
        report = {"assessment": fz.assess(rig, args.controller, params, args.theta0,
                                          args.duration, args.rate)}
        print("\n".join(format_assessment(report["assessment"])))
        if args.search:
            print("\nmotor search (37D family; Kt, Kb ~ N, Jm, Dm ~ N^2 from the 70:1 values):")

            def log(ratio, voltage, results):
                met = sum(r["targets_met"] for r in results)
                worst = next((r for r in results if not r["targets_met"]), None)
                note = "" if worst is None else f"  first miss at {worst['theta0_deg']:g} deg: {'; '.join(worst['reasons'])}"
                print(f"  {ratio:5g}:1 at {voltage:4g} V  {met}/{len(results)} cases{note}", flush=True)

            ratio, voltage, best, results, all_met = fz.search_motors(
                rig, args.controller, params, duration=args.duration, rate=args.rate, log=log)
            how = "meets every target" if all_met else "meets the most targets (none meets all)"
            print(f"recommended: {ratio:g}:1 at {voltage:g} V ({how})")
            report["search"] = {"ratio": ratio, "voltage": voltage, "all_targets_met": all_met,
                                "rig": best.to_dict(), "cases": results}
            if args.write_rig:
                best.save(args.write_rig, header=f"ipb feasibility --search: {ratio:g}:1 at {voltage:g} V")
        if args.json:
            with open(args.json, "w") as fh:
                json.dump(report, fh, indent=2, default=float)
    except (RigError, ControllerError, fz.FeasibilityError, ValueError, OSError) as exc:
        return _fail(str(exc))
    return 0
