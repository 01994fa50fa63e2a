"""Day one on an emulated bench (issue 23): fault detection of `ipb bench check`, motor identification.

    python benchmarks/bench_day_one.py --out out/day_one.json [--workers 2] [--part faults|identify|all]

Faults: every injected fault alone and every compatible pair, each on a bench
with hidden motor constants (motor_seed), and 20 healthy benches (hidden
motor constants only): the check's named faults against the injected ones.
A run is ``exact`` (named exactly the injected faults), ``masked`` (named
no fault that was not injected, and every injected fault it did not name is
one that a SKIPped step would have looked for, the SKIP saying which of the
named faults hid it: ``BenchCheck.hidden``), or ``wrong``.  Identification: 20 hidden motors (+-30 %, seeded) with a dead
band drawn in [0.3, 1.0] V; the relative error and the 95 % interval
coverage of each identifiable combination.  Everything runs on the
in-process emulator (EmulatedBenchLink), whose clock advances as fast as
the CPU allows: bench seconds are the emulated firmware's, wall seconds are
this machine's.
"""
import argparse
import itertools
import json
import multiprocessing
import os
import pickle
import time

import numpy as np

from ipb_daq.bench_check.check import BenchCheck
from ipb_daq.bench_check.session import BenchSession
from ipb_msgs.rig import load_rig
from ipb_sim.daq_emulator import FirmwareEmulator
from ipb_sim.daq_emulator_faults import parse_faults
from ipb_sim.emulated_bench import EmulatedBenchLink, EmulatedHand
from ipb_sim.identify import experiment
from ipb_sim.identify.model_quantities import combinations
from ipb_sim.identify.pipeline import identify
from ipb_sim.identify.steps import from_session

RIG = "upgraded"
FAULTS = ["swap_cart_encoder", "swap_pendulum_encoder", "cart_cpr=8192", "pendulum_cpr=4096", "reverse_motor",
          "dead_limit=left", "dead_limit=right", "stuck_limit=left", "stuck_limit=right", "swap_limits",
          "belt_slip=8N", "deadband=1.5V"]


def compatible(a, b):
    try:
        parse_faults(f"{a},{b}")
    except ValueError:
        return False
    return a.split("=")[0] != b.split("=")[0] or a == b


def outcome(injected, named, hidden):
    """``exact``, ``masked`` or ``wrong`` (the rule in the module docstring)."""
    if named == injected:
        return "exact"
    missed = set(injected) - set(named)
    if named and set(named) < set(injected) and all(hidden.get(f) and set(hidden[f]) <= set(named) for f in missed):
        return "masked"
    return "wrong"


def run_check(job):
    fault, seed = job
    rig = load_rig(RIG)
    spec = parse_faults(",".join(f for f in (fault, f"motor_seed={seed}") if f))
    rng = np.random.default_rng(seed)
    emu = FirmwareEmulator(rig, initial_state=(rng.uniform(-0.15, 0.15), 0, 0, 0), faults=spec)
    wall = time.monotonic()
    with BenchSession(EmulatedBenchLink(emu), rig) as session:
        session.connect()
        check = BenchCheck(session, EmulatedHand(emu), rig, log=lambda _l: None)
        check.run()
        bench_s = session.t
    want = sorted(set(spec.names()) - {"motor_constants"})
    got = check.faults()
    hidden = check.hidden()
    return {"fault": fault, "seed": seed, "injected": want, "named": got, "outcome": outcome(want, got, hidden),
            "hidden": {f: hidden[f] for f in set(want) - set(got) if f in hidden},
            "bench_s": bench_s, "wall_s": time.monotonic() - wall,
            "phases": dict(session.bench_time_by_phase)}


def emulate_identify(rig, spec):
    """The played experiment's steps, bench seconds, phases, wall seconds (one hidden motor)."""
    wall = time.monotonic()
    with BenchSession(EmulatedBenchLink(FirmwareEmulator(rig, faults=spec)), rig) as session:
        session.connect()
        plan = experiment.design(rig)
        experiment.play(session, plan, 0, rig, log=lambda _l: None)
        steps = from_session(session, plan)
        return steps, session.t, dict(session.bench_time_by_phase), time.monotonic() - wall


def run_identify(seed, cache=""):
    rig = load_rig(RIG)
    rng = np.random.default_rng(1000 + seed)
    deadband = float(rng.uniform(0.3, 1.0))
    spec = parse_faults(f"motor_seed={seed},deadband={deadband}V")
    truth = combinations(spec.true_rig(rig), deadband=deadband)
    path = os.path.join(cache, f"identify_{seed}.pkl") if cache else ""
    if path and os.path.exists(path):  # the fit alone, on the steps an earlier run played
        with open(path, "rb") as f:
            steps, bench_s, phases, emulate_s = pickle.load(f)
    else:
        steps, bench_s, phases, emulate_s = emulate_identify(rig, spec)
        if path:
            with open(path, "wb") as f:
                pickle.dump((steps, bench_s, phases, emulate_s), f)
    wall = time.monotonic()
    doc, _, _, _ = identify(steps, rig, log=lambda _l: None)
    out = {"seed": seed, "bench_s": bench_s, "phases": phases, "emulate_wall_s": emulate_s,
           "fit_wall_s": time.monotonic() - wall, "held_out": doc["held_out"],
           "discarded": len(doc["discarded"])}
    for key in ("b", "c", "t_mech", "u0", "M_r", "g"):
        c = doc["combinations"][key]
        out[key] = {"value": c["value"], "stderr": c["stderr"], "truth": truth[key],
                    "rel_err": c["value"] / truth[key] - 1, "rig_file_rel_err": c["rig_file"] / truth[key] - 1
                    if truth[key] else None, "covered": abs(c["value"] - truth[key]) <= 1.96 * c["stderr"]}
    return out


def run_job(job):
    return (job[0], run_check(job[1:]) if job[0] == "check" else run_identify(*job[1:]))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/day_one.json")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--part", choices=["faults", "identify", "all"], default="all")
    ap.add_argument("--healthy", type=int, default=20)
    ap.add_argument("--draws", type=int, default=20)
    ap.add_argument("--no-pairs", action="store_true", help="faults alone and healthy benches only")
    ap.add_argument("--only-pairs", action="store_true", help="the fault pairs only")
    ap.add_argument("--steps-cache", default="", metavar="DIR",
                    help="keep each draw's played steps here; a later run fits them again without emulating")
    args = ap.parse_args()
    jobs = []
    if args.part in ("identify", "all"):
        if args.steps_cache:
            os.makedirs(args.steps_cache, exist_ok=True)
        jobs += [("identify", s, args.steps_cache) for s in range(args.draws)]
    if args.part in ("faults", "all"):
        if not args.only_pairs:
            jobs += [("check", f, 100 + i) for i, f in enumerate(FAULTS)]
            jobs += [("check", "", s) for s in range(args.healthy)]
        if not args.no_pairs:
            jobs += [("check", f"{a},{b}", 200 + i) for i, (a, b) in enumerate(itertools.combinations(FAULTS, 2))
                     if compatible(a, b)]
    # interleave so a partial run has some of each
    ident, checks = [j for j in jobs if j[0] == "identify"], [j for j in jobs if j[0] == "check"]
    order = [j for pair in itertools.zip_longest(checks, ident) for j in pair if j is not None]
    result = {"checks": [], "identify": []}
    with multiprocessing.Pool(args.workers) as pool:
        for kind, r in pool.imap_unordered(run_job, order):
            if kind == "check":
                result["checks"].append(r)
                print(f"check {r['fault'] or 'healthy'} seed {r['seed']}: {r['outcome']} {r['named']} "
                      f"({r['bench_s']:.0f} s bench, {r['wall_s']:.0f} s wall)", flush=True)
            else:
                result["identify"].append(r)
                print(f"identify seed {r['seed']}: " + ", ".join(f"{k} {100 * r[k]['rel_err']:+.2f} %"
                      for k in ("b", "c", "t_mech", "u0", "M_r")), flush=True)
            with open(args.out, "w") as f:  # partial results survive an interrupted run
                json.dump(result, f, indent=1, default=float)
    summarise(result)


def summarise(result):
    checks = result["checks"]
    for kind, sel in (("healthy", lambda r: not r["fault"]), ("alone", lambda r: r["fault"] and "," not in r["fault"]),
                      ("pairs", lambda r: "," in r["fault"])):
        rs = [r for r in checks if sel(r)]
        if rs:
            counts = {o: sum(r["outcome"] == o for r in rs) for o in ("exact", "masked", "wrong")}
            print(f"{kind}: {len(rs)} runs {counts}; bench s median {np.median([r['bench_s'] for r in rs]):.1f}")
    for r in checks:
        if r["outcome"] != "exact":
            print(f"  {r['outcome']}: {r['fault']} -> {r['named']}")
    ids = result["identify"]
    if ids:
        for key in ("b", "c", "t_mech", "u0", "M_r", "g"):
            err = np.array([abs(r[key]["rel_err"]) for r in ids])
            cov = np.mean([r[key]["covered"] for r in ids])
            print(f"{key}: max |err| {100 * err.max():.2f} %, median {100 * np.median(err):.3f} %, "
                  f"95 % coverage {100 * cov:.0f} %")
        print(f"identify bench s median {np.median([r['bench_s'] for r in ids]):.1f}, fit wall s median "
              f"{np.median([r['fit_wall_s'] for r in ids]):.1f}")


if __name__ == "__main__":
    main()
