"""Score term discovery (issue 14) on the discovery suite and on an independent generator's recordings.

    nice -n 10 .venv/bin/python benchmarks/diagnose_discover_score.py [--only TEXT ...] [--json OUT.json]
        [--no-independent | --no-suite] [--duration 16] [--seed 0] [--effects NAME ... | all | none] [--jobs 1 | --scheduler ADDR]

For every case of :mod:`ipb_sim.diagnose.suite_discover` (and, unless
``--no-independent``, the cases of ``tests/discover_independent_plant.py``,
which imports nothing from ipb_sim) it runs ``ipb diagnose --discover`` (the
whole pipeline: nominal refit, the catalogue effects ``--effects`` (default
:data:`EFFECTS`), then the term search forced on)
and prints one row per case:

* group, truth family and coefficient, what was discovered (family,
  coefficient, error), the catalogue findings;
* ``auto``: whether the term search would also have run by itself (the
  catalogue left more than 2x the encoder noise);
* concealment: refit residual over the encoder noise, and which of the
  aggregates (decay time; speed per volt, drift, response lag) the refit
  nominal model reproduces within 2 standard errors
  (:mod:`ipb_sim.diagnose.concealment`);
* every term that passed the held-out test: its coefficient refitted on the held-out part alone
  over the fit part's, with the z of the difference (:mod:`ipb_sim.diagnose.discover.constancy`;
  "NOT CONSTANT" ones are not proposed);
* force-estimate error on group 1: RMS of (estimate - truth) over RMS of the
  truth, both with the nominal features projected out (what the regression
  sees), at 0.1, 0.2 and 0.3 s filter windows.

Targets: right family in >= 80 % of group 1 with the coefficient within
25 %; no term proposed on the nulls and group 2 in >= 90 %.  Group
"absorbed" (the offset centre of mass, which the nominal refit explains to
the noise level: :data:`ipb_sim.diagnose.suite_discover.COM_FACTOR`) is
correct when nothing is proposed, and counted on its own line.
"""
import argparse
import json
import math
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "benchmarks"))

PIVOT_AGGREGATES = ("decay_time",)
CART_AGGREGATES = ("speed_per_volt", "drift_speed", "response_lag")
WINDOWS = (0.1, 0.2, 0.3)
#: Catalogue effects tried before the term search (``--effects``; default: the three whose forms the
#: library's friction and drag terms resemble most, to keep a suite run within an hour on 2 busy cores;
#: ``--effects all`` tries the whole catalogue).
EFFECTS = ["pendulum_coulomb_friction", "cart_coulomb_friction", "pendulum_air_drag"]


def concealment_row(diag, on):
    """Residual ratio and the aggregates matched by the refit nominal model (fit part)."""
    import diagnose_concealment as cc
    rec = diag.rec.slice(0, diag.cut, " [fit]")
    ratio = max(diag.result["fit"]["nominal"]["rms_over_noise"].values())
    names = PIVOT_AGGREGATES if on == "pivot" else CART_AGGREGATES
    q_model = cc.open_loop_prediction(diag.nominal, rec)
    variants = cc.refit_variants(diag.nominal, rec)
    matched = {}
    for n in names:
        try:
            m = cc.compare([n], rec.t, rec.q, q_model, rec.u, model_variants=variants)[0]
            matched[n] = bool(m.matched)
        except cc.ConcealmentError:
            matched[n] = None
    return ratio, matched


def force_error(diag, hidden, states, u, on):
    """Projected relative RMS error of the force estimate against the hidden terms' force, per window."""
    from ipb_sim.diagnose.discover import force_estimate as fe, sparse_fit
    from ipb_sim.diagnose.refit import quantisation_rms
    noise = quantisation_rms(diag.nominal.model.rig)
    n = diag.rec.t.size
    F, tau = fe.true_forces(hidden, states[:n], u[:n])
    truth = F if on == "cart" else tau
    out = {}
    for w in WINDOWS:
        est = fe.estimate(diag.nominal, diag.rec, noise, window_s=w)
        v = est.valid
        A = sparse_fit.absorbers(est, on)[v]
        pe = sparse_fit._project(A, est.signal(on)[0][v])
        pt = sparse_fit._project(A, fe.smooth(truth, est.window)[v])
        out[w] = float(np.sqrt(np.mean((pe - pt) ** 2)) / max(np.sqrt(np.mean(pt ** 2)), 1e-300))
    return out


def _catalogue_score(diag):
    disc = diag.discovery
    return diag.improved if not disc.discovered else disc.base


def run_case(name, group, rec, rig, truth, effects, hidden=None, states=None, u=None):
    from ipb_sim.diagnose.discover import significant_residual
    from ipb_sim.diagnose.pipeline import diagnose
    from ipb_sim.diagnose.refit import quantisation_rms
    t0 = time.monotonic()
    diag = diagnose(rec, rig, discover=True, effects=effects)
    secs = time.monotonic() - t0
    res = diag.result
    disc = res["discovered"]
    on = truth.get("on") or (disc[0]["on"] if disc else "pivot")
    ratio, matched = concealment_row(diag, on)
    row = {"case": name, "group": group, "truth": truth, "seconds": secs,
           "findings": [f["effect"] for f in res["findings"]],
           "discovered": [{"family": d["family"], "on": d["on"], "expression": d["expression"],
                           "coefficient": d["coefficient"], "stderr": d["stderr"]} for d in disc],
           "tried": [{"expression": t["expression"], "finding": t["finding"],
                      "heldout_improvement": t["evidence"]["heldout_improvement"],
                      "coefficient": t["coefficient"], "constancy": t.get("constancy")}
                     for t in res["fit"]["discovery"]["tried"]],
           "partial": [{"family": d["family"], "on": d["on"], "expression": d["expression"],
                        "coefficient": d["coefficient"]} for d in res["fit"]["discovery"].get("partial", [])],
           "final_over_noise": max(res["fit"]["holdout"]["improved_rms"][k] / res["fit"]["nominal"]["noise_rms"][k]
                                   for k in res["fit"]["holdout"]["improved_rms"]),
           "auto": res["fit"]["discovery"]["reason"], "residual_ratio": ratio, "aggregates_matched": matched,
           "verdict": res["fit"]["verdict"]}
    # Would the search have run by itself: does the model with the catalogue findings leave
    # more than 2x the noise (the discovered term, if any, removed)?
    row["auto_would_run"] = bool(significant_residual(_catalogue_score(diag), quantisation_rms(rig), diag.cut))
    if group == "library":
        hit = [d for d in disc if d["family"] == truth["family"]]
        row["family_named"] = bool(hit)
        row["coefficient_error"] = (hit[0]["coefficient"] / truth["coefficient"] - 1) if hit else None
        row["correct"] = bool(hit) and abs(row["coefficient_error"]) <= 0.25
        if hidden:
            row["force_error"] = force_error(diag, hidden, states, u, truth["on"])
    else:
        row["correct"] = not disc
    return row


def suite_rows(only, duration, effects, seed=0):
    from ipb_sim.diagnose import suite
    from ipb_sim.diagnose.data import uniform_recording
    from ipb_sim.diagnose.suite_discover import discover_cases
    from ipb_msgs.rig import load_rig
    from ipb_sim.terms import nominal_terms
    rig = load_rig("thesis")
    for dc in discover_cases(seed=seed, duration=duration):
        if only and not any(o in dc.case.name for o in only):
            continue
        stamps, q, t_u, u, states = suite.simulate_case(dc.case)
        rec = uniform_recording(stamps, q, t_u, u, name=dc.case.name)
        hidden = nominal_terms(suite.true_rig(rig, dc.case))[-len(dc.case.effects):] if dc.case.effects else None
        truth = {"family": dc.family, "on": dc.on, "coefficient": dc.coefficient}
        yield run_case(dc.case.name, dc.group, rec, rig, truth, effects, hidden, states, u)


def independent_rows(only, effects):
    import discover_independent_plant as ip
    from ipb_sim.diagnose.data import uniform_recording
    from ipb_msgs.rig import load_rig
    rig = load_rig("thesis")
    for case in ip.CASES:
        if only and not any(o in "indep_" + case["name"] for o in only):
            continue
        t, q, u = ip.record(case)
        rec = uniform_recording(t, q, t, u, name=case["name"])
        truth = {"family": case.get("family", ""), "on": case.get("on", ""),
                 "coefficient": case.get("coefficient", 0.0)}
        yield run_case("indep_" + case["name"], case["group"], rec, rig, truth, effects)


def _names(args):
    from ipb_sim.diagnose.suite_discover import discover_cases
    import discover_independent_plant as ip
    names = [] if args.no_suite else [dc.case.name for dc in discover_cases(seed=args.seed, duration=args.duration)]
    names += [] if args.no_independent else ["indep_" + c["name"] for c in ip.CASES]
    return [n for n in names if not args.only or any(o in n for o in args.only)]


def _one(job):
    name, duration, effects, seed = job
    warnings.filterwarnings("ignore", module="pysindy")
    gen = independent_rows([name], effects) if name.startswith("indep_") else suite_rows([name], duration, effects, seed)
    return [r for r in gen if r["case"] == name]


def _parallel(args, effects):
    from ipb_sim.diagnose.cluster import map_results
    jobs = [(n, args.duration, effects, args.seed) for n in _names(args)]
    for rows in map_results(_one, jobs, args.jobs, args.scheduler):
        yield from rows


def fmt(row):
    d = row["discovered"]
    found = "; ".join(f"{x['family']} {x['coefficient']:.3g}" for x in d) or "-"
    err = row.get("coefficient_error")
    fe_ = row.get("force_error")
    agg = ",".join(f"{k}={'y' if v else ('n' if v is False else '?')}" for k, v in row["aggregates_matched"].items())
    return (f"| {row['case']} | {row['group']} | {row['truth'].get('family') or '-'} "
            f"{row['truth'].get('coefficient', 0):.3g} | {found} | "
            f"{'-' if err is None else f'{100 * err:+.0f} %'} | {', '.join(row['findings']) or '-'} | "
            f"{row['residual_ratio']:.1f} | {agg} | "
            f"{'-' if not fe_ else ' / '.join(f'{v:.2f}' for v in fe_.values())} | "
            f"{'yes' if row['correct'] else 'NO'} | {row['seconds']:.0f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+")
    ap.add_argument("--json")
    ap.add_argument("--no-independent", action="store_true")
    ap.add_argument("--no-suite", action="store_true", help="only the independent generator's cases")
    ap.add_argument("--from-json", nargs="+", metavar="ROWS.json",
                    help="print the table and summary of rows saved by earlier runs (--json) instead of running")
    ap.add_argument("--duration", type=float, default=16.0)
    ap.add_argument("--seed", type=int, default=0, help="suite seed (recordings seeded seed * 1000 + 500 + k; "
                    "the independent generator's cases keep their own seeds)")
    ap.add_argument("--jobs", type=int, default=1,
                    help="cases scored on a Dask LocalCluster of this many workers (rows in suite order)")
    ap.add_argument("--scheduler", help="cases scored on the Dask scheduler at this address (tcp://HOST:8786)")
    ap.add_argument("--effects", nargs="+", default=EFFECTS, help="catalogue effects tried first ('all': every one, 'none': no catalogue search)")
    args = ap.parse_args()
    effects = None if args.effects == ["all"] else [] if args.effects == ["none"] else list(args.effects)
    warnings.filterwarnings("ignore", module="pysindy")
    rows = []
    print("| case | group | truth | discovered | coef. error | catalogue findings | refit/noise | "
          "aggregates matched | force-estimate error 0.1/0.2/0.3 s | correct | s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|", flush=True)
    gens = [] if args.no_suite else [suite_rows(args.only, args.duration, effects, args.seed)]
    if not args.no_independent:
        gens.append(independent_rows(args.only, effects))
    if (args.jobs > 1 or args.scheduler) and not args.from_json:
        gens = [_parallel(args, effects)]
    if args.from_json:
        gens = [[{**r, "force_error": {float(k): v for k, v in (r.get("force_error") or {}).items()}}
                 for f in args.from_json for r in json.loads(Path(f).read_text())]]
    for gen in gens:
        for row in gen:
            rows.append(row)
            print(fmt(row), flush=True)
            if args.json and not args.from_json:
                Path(args.json).write_text(json.dumps(rows, indent=1))
    for group in ("library", "outside", "null", "absorbed"):
        g = [r for r in rows if r["group"] == group]
        if g:
            ok = sum(r["correct"] for r in g)
            what = "right family, coefficient within 25 %" if group == "library" else "no term proposed"
            print(f"{group}: {ok}/{len(g)} = {100 * ok / len(g):.0f} % {what}")
    lib = [r for r in rows if r["group"] == "library"]
    if lib:
        named = sum(r["family_named"] for r in lib)
        print(f"library: family named in {named}/{len(lib)}")
    nulls = [r for r in rows if r["group"] in ("outside", "null")]
    if nulls:
        ok = sum(r["correct"] for r in nulls)
        print(f"nulls + outside: {ok}/{len(nulls)} = {100 * ok / len(nulls):.0f} % no term proposed")
    auto = [r for r in rows if "auto_would_run" in r]
    if auto:
        # The default path (no --discover): the search runs only where it would have run by itself.
        lib_a = [r for r in auto if r["group"] == "library"]
        oth_a = [r for r in auto if r["group"] in ("outside", "null")]
        print(f"default path (search only when it triggers by itself): library "
              f"{sum(r['correct'] and r['auto_would_run'] for r in lib_a)}/{len(lib_a)} right; nulls + outside "
              f"{sum(r['correct'] or not r['auto_would_run'] for r in oth_a)}/{len(oth_a)} no term proposed; "
              f"triggered on {sum(r['auto_would_run'] for r in auto)}/{len(auto)} cases")
    part = [r for r in rows if r.get("partial")]
    if part:
        print("partial explanations (not proposed): " + ", ".join(
            f"{r['case']}: {'; '.join(p['expression'] for p in r['partial'])}" for r in part))
    const = [(r["case"], t) for r in rows for t in r["tried"] if t.get("constancy")]
    if const:
        # Every term that passed the held-out test: its coefficient refitted on the held-out part
        # alone (discover.constancy); "not constant" ones were not proposed.
        print("held-out coefficient / fit-part coefficient (z) of the terms that passed the held-out test: " + ", ".join(
            f"{c}: {t['expression']} {1 + t['constancy']['drift']:.2f} ({t['constancy']['z']:+.1f})"
            f"{'' if t['constancy']['constant'] else ' NOT CONSTANT'}" for c, t in const))
    secs = [r["seconds"] for r in rows]
    print(f"seconds per case (whole diagnosis): median {np.median(secs):.0f}, max {np.max(secs):.0f}, "
          f"total {np.sum(secs):.0f}")
    fe_rows = [r["force_error"] for r in rows if r.get("force_error")]
    if fe_rows:
        for w in WINDOWS:
            vals = [f[w] for f in fe_rows if math.isfinite(f[w])]
            print(f"force-estimate projected relative error, window {w} s: median {np.median(vals):.2f}, "
                  f"max {np.max(vals):.2f} (n={len(vals)})")


if __name__ == "__main__":
    main()
