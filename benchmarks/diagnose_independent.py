"""``ipb diagnose`` on open-loop recordings from an independently written generator.

Usage::

    python benchmarks/diagnose_independent.py [--only NAME ...] [--jobs 2 | --scheduler tcp://HOST:8786] [--out rows.json]
    python benchmarks/diagnose_independent.py --long [--whole] ...   # 160 s recordings, with or without the stretch

The recordings come from ``tests/independent_plant.py`` (its own equations,
integrator, friction smoothing, delay, encoder model and random slips; no
``ipb_sim`` import), so they test the diagnoser on data its own plant model did
not make.  Per case the script prints the truth, the findings with their
parameters and stated 95 % intervals (1.96 stderr), whether each true value is
inside its interval, the indistinguishable pairs and the time; then the share of
correct top findings, false findings on the nulls, parameters within +-25 % and
the interval coverage.
"""
import argparse
import functools
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from independent_plant import CART_FORCE, THESIS, Generator, square_wave, voltage_steps  # noqa: E402
from independent_relay import RelayCart, set_point_steps  # noqa: E402
from ipb_sim.diagnose.cluster import map_results  # noqa: E402

CART_FORCE_RIG = {"name": "cart_force", "gravity": 9.81, "cart": {"mass": 2.0, "viscous_friction": 4.0},
                  "actuator": {"type": "force", "gain": 5.0, "input_limit": 10.0},
                  "encoders": {"counts_per_rev": 10000, "cart_pulley_radius": 0.006},
                  "track": {"length": 3.0}}

#: name -> (bench, effects, excitation, rate_hz, duration_s, seed).  ``truth`` maps the
#: generator's effects to the catalogue's names and parameters.
CASES = {
    "null_steps": ("thesis", {}, "steps", 500.0, 40.0, 1),
    "null_steps_swing": ("thesis", {}, "steps_swing", 500.0, 40.0, 2),
    "slips_random_1": ("thesis", {"slips": {"share": 0.5, "max_counts": 4}}, "steps_swing", 500.0, 40.0, 3),
    "slips_random_2": ("thesis", {"slips": {"share": 0.5, "max_counts": 4}}, "steps", 500.0, 40.0, 4),
    "delay_32ms": ("thesis", {"delay": 0.032}, "steps", 500.0, 40.0, 5),
    "delay_20ms+pivot_coulomb": ("thesis", {"delay": 0.020, "pivot_coulomb": 2.5e-4}, "steps_swing",
                                 500.0, 40.0, 6),
    "cart_coulomb_15N": ("thesis", {"cart_coulomb": 15.0}, "steps", 500.0, 40.0, 7),
    # Issue 24: a delay between samples (1.5 samples) with cart dry friction.
    "delay_3ms+cart_coulomb": ("thesis", {"delay": 0.003, "cart_coulomb": 5.0}, "steps", 500.0, 40.0, 14),
    "pivot_coulomb": ("thesis", {"pivot_coulomb": 2.5e-4}, "swing", 500.0, 40.0, 8),
    "cart_only_coulomb": ("cart_force", {"cart_coulomb": 0.5}, "square", 150.0, 20.0, 9),
    "cart_only_tilt": ("cart_force", {"tilt": 0.01}, "square", 150.0, 20.0, 10),
    "cart_only_tilt+coulomb": ("cart_force", {"tilt": 0.01, "cart_coulomb": 0.5}, "square", 150.0, 20.0, 11),
    "cart_only_null": ("cart_force", {}, "square", 150.0, 20.0, 12),
    # Moves one way only: a tilt and Coulomb friction are the same constant force here.
    "cart_only_one_way_coulomb": ("cart_force", {"cart_coulomb": 0.5}, "one_way", 150.0, 10.0, 13),
    # Issue 24 part 7: a relay loop (tests/independent_relay.py), dry friction 0.7 N moving
    # towards +x and 0.3 N towards -x: 0.5 N of symmetric friction and a constant -0.2 N.
    "relay_cart_unequal_friction": ("cart_force", {"friction_plus": 0.7, "friction_minus": 0.3}, "relay",
                                    150.0, 20.0, 15),
}

#: 160 s recordings (``--long``): fit parts of 112 s, so the search tries the candidates on a
#: 40 s stretch first (``ipb_sim.diagnose.stretch``; ``--whole`` fits them all on all data).
#: The effects are smaller than the 40 s cases' (a long recording should find less with more data).
LONG_CASES = {
    "long_null_steps": ("thesis", {}, "steps", 500.0, 160.0, 21),
    "long_null_steps_swing": ("thesis", {}, "steps_swing", 500.0, 160.0, 22),
    "long_cart_coulomb_5N": ("thesis", {"cart_coulomb": 5.0}, "steps", 500.0, 160.0, 23),
    "long_delay_6ms": ("thesis", {"delay": 0.006}, "steps", 500.0, 160.0, 24),
    "long_pivot_coulomb": ("thesis", {"pivot_coulomb": 1.2e-4}, "swing", 500.0, 160.0, 25),
    "long_delay_3ms+cart_coulomb": ("thesis", {"delay": 0.003, "cart_coulomb": 5.0}, "steps", 500.0, 160.0, 26),
}

_NAMES = {"pivot_coulomb": ("pendulum_coulomb_friction", "torque"),
          "cart_coulomb": ("cart_coulomb_friction", "force"), "air_drag": ("pendulum_air_drag", "coefficient"),
          "delay": ("input_delay", "delay"), "tilt": ("track_tilt", "angle")}


def make_recording(name):
    """``(t, q, u, truth, rig)`` of case ``name``; ``truth`` is ``{effect: {param: value}}``."""
    bench_name, effects, exc, rate, duration, seed = {**CASES, **LONG_CASES}[name]
    bench = THESIS if bench_name == "thesis" else CART_FORCE
    rng = np.random.default_rng(seed)
    n = int(round(duration * rate))
    if exc == "relay":  # closed loop: the command follows the measured position
        f_plus, f_minus = effects["friction_plus"], effects["friction_minus"]
        t, q, u = RelayCart(bench, f_plus, f_minus, rate_hz=rate).record(set_point_steps(n, rate))
        # while moving: the mean friction plus a constant force (f_minus - f_plus) / 2 on +x,
        # which a tilt makes as -m g sin(angle)
        angle = math.asin((f_plus - f_minus) / 2 / (bench["cart_mass"] * bench["g"]))
        return t, q, u, {"cart_coulomb_friction": {"force": 0.5 * (f_plus + f_minus)},
                         "track_tilt": {"angle": angle}}, bench_name
    theta0 = 0.0
    if exc in ("steps", "steps_swing"):
        u = voltage_steps(n, rate, rng)
    elif exc == "square":
        u = square_wave(n, rate, 0.5, 2.0)
    elif exc == "one_way":  # forward only, three force levels (the cart never turns)
        u = np.repeat([0.0, 0.3, 0.15, 0.25, 0.12], int(np.ceil(n / 5)))[:n]
    else:
        u = np.zeros(n)
    if exc in ("swing", "steps_swing"):
        theta0 = float(rng.uniform(0.6, 1.2))
    gen = Generator(bench, effects, rate_hz=rate, seed=seed)
    t, q, u = gen.record(u, (0.0, theta0, 0.0, 0.0))
    truth = {}
    for key, value in effects.items():
        if key in _NAMES:
            eff, par = _NAMES[key]
            truth.setdefault(eff, {})[par] = value
    if "slips" in effects:
        events = gen.slip_truth()
        truth["pendulum_encoder_slip"] = {"events": [list(e) for e in events]}
    return t, q, u, truth, bench_name


def _rig(bench_name):
    from ipb_msgs.rig import load_rig, rig_from_dict
    return load_rig("thesis") if bench_name == "thesis" else rig_from_dict(CART_FORCE_RIG)


def run_case(name, whole=False):
    from ipb_sim.diagnose.data import uniform_recording
    from ipb_sim.diagnose.pipeline import diagnose
    t, q, u, truth, bench_name = make_recording(name)
    rec = uniform_recording(t, q, t, u, name=name)
    t0, c0 = time.monotonic(), time.process_time()
    res = diagnose(rec, _rig(bench_name), whole=whole).to_json()
    return {"name": name, "truth": truth, "seconds": time.monotonic() - t0, "cpu_seconds": time.process_time() - c0,
            "stretch": res["fit"]["stretch"],
            "cut_time": res["fit"]["holdout"]["start"],
            "findings": [{"effect": f["effect"], "parameters": f["parameters"], "stderr": f["stderr"],
                          "heldout": f["evidence"]["heldout_improvement"]} for f in res["findings"]],
            "indistinguishable": res["indistinguishable"], "verdict": res["fit"]["verdict"],
            "separating": res["fit"].get("separating_experiments", []),
            "candidates": [{k: c.get(k) for k in ("effect", "finding", "parameters", "stderr")}
                           | {"heldout": c.get("evidence", {}).get("heldout_improvement")}
                           for c in res["fit"]["candidates"]]}


def slip_comparison(true_events, found, cut_time, tol_s=0.03):
    """Matched slip events in the fit part: ``(n_true, n_found, [(true, found)], n_false)``."""
    true_fit = [(tt, s) for tt, s in true_events if tt < cut_time]
    got = [(found[f"time_{k}"], found[f"size_{k}"]) for k in range(1, int(found.get("events", 0)) + 1)]
    pairs, used = [], set()
    for tt, s in true_fit:
        best = min((j for j in range(len(got)) if j not in used and abs(got[j][0] - tt) <= tol_s),
                   key=lambda j: abs(got[j][0] - tt), default=None)
        if best is not None:
            used.add(best)
            pairs.append((s, got[best][1]))
    return len(true_fit), len(got), pairs, len(got) - len(used)


def score(rows):
    """Correct top findings, false findings on nulls, parameter errors and interval coverage."""
    out = {"correct": 0, "effect_cases": 0, "null_false": 0, "nulls": 0, "errors": [], "inside": 0,
           "intervals": 0}
    for row in rows:
        truth = row["truth"]
        top = row["findings"][0]["effect"] if row["findings"] else None
        if not truth:
            out["nulls"] += 1
            out["null_false"] += bool(row["findings"])
            row["correct"] = not row["findings"]
            continue
        out["effect_cases"] += 1
        row["correct"] = top in truth
        out["correct"] += row["correct"]
        row["checks"] = []
        for f in row["findings"]:
            if f["effect"] not in truth:
                continue
            if f["effect"] == "pendulum_encoder_slip":
                n_true, n_found, pairs, n_false = slip_comparison(truth[f["effect"]]["events"],
                                                                 f["parameters"], row["cut_time"])
                row["slips"] = {"true_in_fit": n_true, "found": n_found, "matched": len(pairs),
                                "false": n_false}
                for s_true, s_found in pairs:
                    out["errors"].append((s_found - s_true) / abs(s_true))
                continue
            for key, true in truth[f["effect"]].items():
                got, se = f["parameters"][key], f["stderr"].get(key, 0.0)
                err = (got - true) / abs(true)
                inside = abs(got - true) <= 1.96 * se
                out["errors"].append(err)
                out["intervals"] += 1
                out["inside"] += inside
                row["checks"].append({"param": f"{f['effect']}.{key}", "true": true, "found": got,
                                      "stderr": se, "error": err, "inside_95": bool(inside)})
    return out


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", nargs="+")
    parser.add_argument("--jobs", type=int, default=1,
                        help="cases on a Dask LocalCluster of this many workers (1: in this process)")
    parser.add_argument("--scheduler", help="cases on the Dask scheduler at this address (tcp://HOST:8786)")
    parser.add_argument("--out")
    parser.add_argument("--long", action="store_true", help="the 160 s cases (LONG_CASES) instead")
    parser.add_argument("--whole", action="store_true",
                        help="every candidate on all data (ipb diagnose --whole: no stretch on long recordings)")
    args = parser.parse_args(argv)
    # In the order of --only (the first named run first), each case once.
    cases = LONG_CASES if args.long else CASES
    names = list(dict.fromkeys(n for o in (args.only or [""]) for n in cases if o in n))
    t0 = time.monotonic()
    rows = []

    def keep(row):  # partial results survive an interrupted run
        rows.append(row)
        print(f"  {row['name']}: {[f['effect'] for f in row['findings']] or 'none'} ({row['seconds']:.0f} s)",
              file=sys.stderr, flush=True)
        if args.out:
            Path(args.out).write_text(json.dumps(rows, indent=2, default=float))

    for row in map_results(functools.partial(run_case, whole=args.whole), names, args.jobs, args.scheduler):
        keep(row)
    s = score(rows)
    for row in rows:
        found = ", ".join(f"{f['effect']} {_fmt(f)}" for f in row["findings"]) or "(none)"
        print(f"{row['name']:28s} {'Y' if row['correct'] else 'n'}  {row['seconds']:5.0f} s "
              f"({row['cpu_seconds']:.0f} s CPU)  {found}")
        if row["stretch"]:
            print(f"    stretch {row['stretch']['start']:.0f} .. {row['stretch']['end']:.0f} s: on to all data "
                  f"{sorted(row['stretch']['kept']) or 'none'}")
        for c in row.get("checks", []):
            print(f"    {c['param']}: true {c['true']:.4g}, found {c['found']:.4g} ± {1.96 * c['stderr']:.2g} "
                  f"(95 %), error {100 * c['error']:+.1f} %, inside: {c['inside_95']}")
        if "slips" in row:
            print(f"    slips in the fit part: {row['slips']}")
        for tie in row["separating"]:
            print(f"    indistinguishable {tie['effects']}: {tie['experiment']}")
        if not row["findings"]:
            print(f"    verdict: {row['verdict']}")
    n = len(rows)
    errs = np.abs(s["errors"])
    print(f"\ncases {n}: correct top finding {s['correct'] + s['nulls'] - s['null_false']}/{n}; "
          f"effect cases {s['correct']}/{s['effect_cases']}; false findings on nulls "
          f"{s['null_false']}/{s['nulls']}")
    if errs.size:
        print(f"parameters within +-25 %: {int(np.sum(errs <= 0.25))}/{errs.size}, "
              f"median |error| {100 * float(np.median(errs)):.1f} %")
    if s["intervals"]:
        print(f"95 % interval coverage: {s['inside']}/{s['intervals']}")
    print(f"total {time.monotonic() - t0:.0f} s, {args.jobs} job(s)")
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=2, default=float))
    return 0


def _fmt(f):
    p, e = f["parameters"], f["stderr"]
    if f["effect"] == "pendulum_encoder_slip":
        return f"({int(p.get('events', 0))} events, total {1e3 * p.get('offset', 0.0):+.3g} mrad)"
    return "(" + ", ".join(f"{k} {v:.4g} ± {1.96 * e.get(k, 0.0):.2g}" for k, v in p.items()) + ")"


if __name__ == "__main__":
    sys.exit(main())
