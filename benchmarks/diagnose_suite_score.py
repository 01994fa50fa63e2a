"""Score ``ipb diagnose`` on the concealed-effect suite: confusion table and parameter recovery.

Usage::

    python benchmarks/diagnose_suite_score.py SUITE_DIR [--jobs 2 | --scheduler tcp://HOST:8786] [--out results.json]

``SUITE_DIR`` is written by ``ipb bench-suite SUITE_DIR`` (generated here if it
has no manifest).  For every case it runs the diagnosis in-process, then
prints per case: the truth, the top finding, whether it is correct, both
concealment measures of ``diagnose_concealment.py`` beside it (open loop; closed loop: ``closed_loop_concealment.py``) (1: nominal-refit
residual RMS over the encoder quantisation RMS, worst signal, concealed when
<= 2; 2: the effect's aggregates from the data and from an open-loop run of the
refit nominal model, as |difference| / its standard error, concealed when every
one is <= 2), which criterion conceals the case, and the
relative error of each recovered parameter (for encoder slip, per event in the fit part: the
count of events found against the true count, and each true event's size against the found event
within 30 ms of it, a missed event counting as -100 %; slips in the held-out part are estimated
there and not scored), whether each true value lies inside the stated 95 % interval (found +- 1.96
stderr; the coverage is printed per parameter); then the confusion table (true
effect vs top finding, nulls included), the share of correct top findings,
false findings on nulls and the parameter errors.  Nothing here is tuned per
case: every case runs the same ``diagnose`` with default settings.
"""
import argparse
import json
import math
import os
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from ipb_sim.diagnose.cluster import map_results


def _closed_loop_concealment(entry, diag, residual_ratio):
    """Concealment of a closed-loop case: balancing KPIs against twin runs (closed_loop_concealment.py).

    Criteria: ``residual`` (refit RMS <= 2x quantisation), ``kpi`` (every KPI
    of the recording within 2 standard errors of the same closed-loop run of
    the true nominal rig), ``kpi_refit`` (... of the diagnosis's refit nominal
    rig), ``kpi_fit`` (... of the rig file's model with its values tuned inside
    their tolerance, ``closed_loop_concealment.kpi_fit``; tried only when the
    others do not conceal).  Returned in the open-loop layout, the KPIs as ``aggregates``.
    """
    from closed_loop_concealment import Z_TOLERANCE, concealment, kpi_fit
    from ipb_sim.diagnose.result import model_rig
    from ipb_control.suite_closed_loop import ClosedLoopCase
    case = ClosedLoopCase(**{k: v for k, v in entry.items() if k != "bag"})
    by_true = concealment(case)
    by_refit = concealment(case, twin_rig=model_rig(diag.nominal, {}))
    aggregates = [{"aggregate": f"{r['kpi']}", "data": r["data"], "model": r["twin"], "unit": "",
                   "relative": (r["twin"] - r["data"]) / r["data"] if r["data"] else 0.0, "z": r["z"],
                   "sigma_data": 0.0, "sigma_refit": 0.0, "matched": r["z"] <= Z_TOLERANCE}
                  for r in by_true["kpis"]]
    refit_z = {r["kpi"]: r["z"] for r in by_refit["kpis"]}
    by = [name for name, ok in (("residual", residual_ratio <= 2.0), ("kpi", by_true["concealed"]),
                                ("kpi_refit", by_refit["concealed"])) if ok]
    fit = None
    if entry["effects"] and not by:  # the costlier criterion only where the others do not conceal
        fit = kpi_fit(case)
        if fit["concealed"]:
            by.append("kpi_fit")
    return {"residual_ratio": residual_ratio, "aggregates": aggregates,
            "aggregate_concealed": by_true["concealed"] or by_refit["concealed"],
            "refit_twin_z": refit_z, "kpi_fit": fit, "concealed_by": by if entry["effects"] else []}


def _run_case(args):
    folder, entry, rig_name, closed = args
    from ipb_sim.diagnose.data import load_bag_recording
    from ipb_sim.diagnose.pipeline import diagnose
    from ipb_msgs.rig import load_rig
    rig = load_rig(rig_name)
    t0 = time.monotonic()
    c0 = time.process_time()
    rec = load_bag_recording(Path(folder) / entry["bag"])
    diag = diagnose(rec, rig)
    res = diag.result
    cpu = time.process_time() - c0
    seconds = time.monotonic() - t0
    from ipb_sim.effects import cart_reversal_times
    fit_reversal_times = cart_reversal_times(rec.t[:diag.cut], rec.q[:diag.cut, 0])
    fit_reversals = int(fit_reversal_times.size)
    ratio = max(res["fit"]["nominal"]["rms_over_noise"].values())
    if closed:
        conceal = _closed_loop_concealment(entry, diag, ratio)
    else:
        from diagnose_concealment import concealment
        conceal = concealment([e["name"] for e in entry["effects"]], rec.slice(0, diag.cut), diag.nominal,
                              res["fit"]["nominal"]["rms_over_noise"])
    return {"name": entry["name"], "truth": [e["name"] for e in entry["effects"]],
            "truth_params": entry["effects"],
            "findings": [f["effect"] for f in res["findings"]],
            "found_params": {f["effect"]: f["parameters"] for f in res["findings"]},
            "found_stderr": {f["effect"]: f["stderr"] for f in res["findings"]},
            "indistinguishable": res["indistinguishable"],
            "concealment": conceal["residual_ratio"],
            "concealment_detail": conceal,
            "rms_over_noise": res["fit"]["nominal"]["rms_over_noise"],
            "holdout_improvement": res["fit"]["holdout"]["improvement"],
            "candidates": res["fit"]["candidates"],
            "fit_reversals": fit_reversals,
            "failure": res["fit"]["nominal"].get("failure"),
            "held": sorted(res["fit"]["nominal"].get("held", {})),
            "cpu_seconds": cpu,
            "fit_reversal_times": [float(v) for v in fit_reversal_times],
            "cut_time": float(rec.t[diag.cut]),
            "seconds": seconds}


#: A found slip event matches a true one within this time [s].
SLIP_MATCH_S = 0.03


def _true_slips(spec, row):
    """True slip events ``[(time, size)]`` in the fit part (uniform slips at the first reversals)."""
    events = []
    if spec.get("events"):
        step = spec["offset"] / spec["events"]
        events += [(tr, step) for tr in row["fit_reversal_times"][:int(spec["events"])]]
    k = 1
    while f"size_{k}" in spec:
        if spec[f"size_{k}"] != 0.0 and spec[f"time_{k}"] < row["cut_time"]:
            events.append((spec[f"time_{k}"], spec[f"size_{k}"]))
        k += 1
    return sorted(events)


def _slip_errors(spec, found, found_se, row):
    """Per-event comparison: count error, each matched event's size error and 95 % interval check."""
    true = _true_slips(spec, row)
    if "time_1" in found:
        got = [(found[f"time_{k}"], found[f"size_{k}"], found_se.get(f"size_{k}", 0.0))
               for k in range(1, int(found.get("events", 0)) + 1)]
    else:  # the uniform form: the same slip at each of the first ``events`` reversals
        n = int(found.get("events", 0))
        got = [(tr, found["offset"] / n, found_se.get("offset", 0.0) / n)
               for tr in row["fit_reversal_times"][:n]]
    errs, inside, used = {}, [], set()
    if true:
        errs["pendulum_encoder_slip.events"] = (len(got) - len(true)) / len(true)
    for tt, st in true:
        j = min((j for j in range(len(got)) if j not in used and abs(got[j][0] - tt) <= SLIP_MATCH_S),
                key=lambda j: abs(got[j][0] - tt), default=None)
        if j is None:
            errs[f"pendulum_encoder_slip.size@{tt:.2f}s"] = -1.0  # missed: counts as a 100 % error
            continue
        used.add(j)
        errs[f"pendulum_encoder_slip.size@{tt:.2f}s"] = (got[j][1] - st) / abs(st)
        inside.append(("pendulum_encoder_slip.size", abs(got[j][1] - st) <= 1.96 * got[j][2]))
    row["slip_events"] = {"true": len(true), "found": len(got), "matched": len(used),
                          "false": len(got) - len(used)}
    return errs, inside


def _param_errors(row):
    errs = {}
    row["interval_checks"] = []
    for spec in row["truth_params"]:
        name = spec["name"]
        if name not in row["found_params"]:
            continue
        found = row["found_params"][name]
        se = row["found_stderr"][name]
        if name == "pendulum_encoder_slip":
            e, inside = _slip_errors(spec, found, se, row)
            errs.update(e)
            row["interval_checks"] += inside
            continue
        for key, true in spec.items():
            if key == "name" or true == 0:
                continue
            got = found.get(key)
            if got is not None:
                errs[f"{name}.{key}"] = (got - true) / abs(true)
                row["interval_checks"].append((f"{name}.{key}", abs(got - true) <= 1.96 * se.get(key, 0.0)))
    return errs


def _score(rows):
    confusion = defaultdict(Counter)
    correct = tie_ok = 0
    null_false = null_n = 0
    all_errs = []
    for row in rows:
        top = row["findings"][0] if row["findings"] else "(none)"
        truth = row["truth"]
        label = "+".join(truth) if truth else "(null)"
        confusion[label if len(truth) < 2 else "(pair)"][top if top in truth or top == "(none)"
                                                          or len(truth) < 2 else "(other)"] += 1
        if not truth:
            null_n += 1
            null_false += bool(row["findings"])
            row["correct"] = not row["findings"]
        else:
            row["correct"] = top in truth
            row["correct_or_tie"] = row["correct"] or any(top in p and any(t in p for t in truth)
                                                          for p in row["indistinguishable"])
            tie_ok += row["correct_or_tie"]
        correct += row["correct"]
        row["param_errors"] = _param_errors(row)
        all_errs += list(row["param_errors"].values())
    return confusion, correct, tie_ok, null_false, null_n, all_errs


#: Column labels of the concealment criteria.
_SHORT = {"residual": "res", "aggregate": "agg", "aggregate_fit": "aggfit", "kpi": "kpi",
          "kpi_refit": "kpiref", "kpi_fit": "kpifit"}


def _print_concealment(rows, n_eff, concealed):
    eff = [r for r in rows if r["truth"]]
    by_agg = [r for r in eff if r["concealment_detail"]["aggregate_concealed"]]
    either = [r for r in eff if r["concealment_detail"]["concealed_by"]]
    ratios = [r["concealment"] for r in eff]
    print(f"concealment: by the residual criterion (refit RMS <= 2x quantisation) {concealed}/{n_eff}; "
          f"by the aggregate criterion {len(by_agg)}/{n_eff}; by at least one {len(either)}/{n_eff}")
    per_criterion = Counter(b for r in eff for b in r["concealment_detail"]["concealed_by"])
    print("  cases concealed per criterion (the fits are tried only where the others do not conceal): "
          + ", ".join(f"{k} {v}" for k, v in sorted(per_criterion.items())))
    for r in eff:
        fit = r["concealment_detail"].get("kpi_fit") or r["concealment_detail"].get("aggregate_fit")
        if fit:
            print(f"  {r['name']}: tuned nominal {'conceals' if fit['concealed'] else 'does NOT conceal'} "
                  f"after {fit['runs']} runs, max z {max(fit['z'].values(), default=math.nan):.2f}, factors "
                  + ", ".join(f"{k.split('.')[-1]} x{v:.3f}" for k, v in sorted(fit["factors"].items())))
    if eff:
        print(f"  residual ratio over effect cases {min(ratios):.2f} .. {max(ratios):.2f} "
              f"(median {float(np.median(ratios)):.2f})")
    per = defaultdict(list)
    for r in eff:
        for a in r["concealment_detail"]["aggregates"]:
            per[a["aggregate"]].append((a["z"], a["relative"]))
    for name, vals in sorted(per.items()):
        z = [v[0] for v in vals]
        rel = [abs(v[1]) for v in vals]
        print(f"  {name}: z {min(z):.2f} .. {max(z):.2f} over {len(z)} effect cases, "
              f"|model - data| / data {100 * min(rel):.2f} .. {100 * max(rel):.2f} %")
    nulls = [a for r in rows if not r["truth"] for a in r["concealment_detail"]["aggregates"]]
    if nulls:
        print(f"  check on null cases (true model family): {sum(a['matched'] for a in nulls)}/{len(nulls)} "
              f"aggregates matched, z {min(a['z'] for a in nulls):.2f} .. {max(a['z'] for a in nulls):.2f}")
    missed = [r["name"] for r in eff if not r["concealment_detail"]["concealed_by"]]
    if missed:
        print(f"  NOT concealed by any criterion: {', '.join(missed)}")


def _print_coverage(rows):
    """Share of true values inside the stated 95 % intervals (found value +- 1.96 stderr)."""
    per = defaultdict(list)
    for row in rows:
        for key, inside in row.get("interval_checks", []):
            per[key].append(bool(inside))
    allc = [v for vals in per.values() for v in vals]
    if not allc:
        return
    print(f"95 % interval coverage (true value inside found +- 1.96 stderr): {sum(allc)}/{len(allc)} "
          f"= {100 * sum(allc) / len(allc):.0f} %")
    for key, vals in sorted(per.items()):
        print(f"  {key}: {sum(vals)}/{len(vals)}")
    slips = [r["slip_events"] for r in rows if "slip_events" in r]
    if slips:
        print(f"slip events in the fit parts: true {sum(s['true'] for s in slips)}, found "
              f"{sum(s['found'] for s in slips)}, matched {sum(s['matched'] for s in slips)}, "
              f"false {sum(s['false'] for s in slips)}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("suite_dir")
    parser.add_argument("--jobs", type=int, default=1,
                        help="cases on a Dask LocalCluster of this many workers (1: in this process)")
    parser.add_argument("--scheduler", help="cases on the Dask scheduler at this address (tcp://HOST:8786)")
    parser.add_argument("--out", help="write per-case results JSON here")
    parser.add_argument("--only", nargs="+", help="only cases whose name contains one of these")
    parser.add_argument("--from-json", help="print the tables from a previous --out file (no diagnosis)")
    args = parser.parse_args(argv)
    if args.from_json:
        rows = json.loads(Path(args.from_json).read_text())
        manifest = json.loads((Path(args.suite_dir) / "manifest.json").read_text())
        return _report(rows, manifest, args, time.monotonic())
    folder = Path(args.suite_dir)
    if not (folder / "manifest.json").exists():
        from ipb_sim.diagnose.suite import write_suite
        print(f"generating the suite in {folder} ...", file=sys.stderr)
        write_suite(folder)
    manifest = json.loads((folder / "manifest.json").read_text())
    cases = [c for c in manifest["cases"] if not args.only or any(o in c["name"] for o in args.only)]
    closed = manifest.get("loop") == "closed"
    jobs = [(str(folder), c, manifest["rig"], closed) for c in cases]
    rows = []
    t0 = time.monotonic()
    def keep(row):  # the rows so far are saved after every case (``--from-json`` reads them)
        rows.append(row)
        print(f"  {row['name']}: {row['findings'] or 'none'} ({row['seconds']:.0f} s)", file=sys.stderr,
              flush=True)
        if args.out:
            Path(args.out).write_text(json.dumps(rows, indent=2))

    for row in map_results(_run_case, jobs, args.jobs, args.scheduler, ordered=False):
        keep(row)
    return _report(rows, manifest, args, t0)


def _report(rows, manifest, args, t0):
    confusion, correct, tie_ok, null_false, null_n, errs = _score(rows)
    print(f"{'case':52s} {'resid':>5s} {'aggr z':>6s} {'by':13s} {'top finding':26s} ok  parameter errors")
    for row in rows:
        top = row["findings"][0] if row["findings"] else "(none)"
        perr = ", ".join(f"{k.split('.')[-1]} {100 * v:+.0f} %" for k, v in row["param_errors"].items())
        c = row["concealment_detail"]
        zmax = max((a["z"] for a in c["aggregates"]), default=math.nan)
        by = "+".join(_SHORT.get(b, b) for b in c["concealed_by"]) or ("-" if row["truth"] else "(null)")
        print(f"{row['name']:52s} {c['residual_ratio']:5.2f} {zmax:6.2f} {by:13s} {top:26s} "
              f"{'Y' if row['correct'] else 'n'}   {perr}")
    print("\naggregates per case (data, refit nominal model open loop, |difference| / sigma; "
          "decay-time differences are of decay rates)")
    for row in rows:
        for a in row["concealment_detail"]["aggregates"]:
            print(f"  {row['name']:50s} {a['aggregate']:15s} data {a['data']:+.5g} model {a['model']:+.5g} "
                  f"{a['unit']}  ({100 * a['relative']:+.2f} %)  z {a['z']:.2f}  "
                  f"(sigma data {a['sigma_data']:.2g}, refit {a['sigma_refit']:.2g})")
    labels = sorted(confusion)
    cols = sorted({c for r in confusion.values() for c in r})
    print("\nconfusion (rows: truth, columns: top finding)")
    short = {c: c.replace("pendulum_", "p_").replace("cart_", "c_").replace("_friction", "")[:14] for c in cols}
    print(f"{'':28s}" + "".join(f"{short[c]:>15s}" for c in cols))
    for lab in labels:
        print(f"{lab[:28]:28s}" + "".join(f"{confusion[lab].get(c, 0):15d}" for c in cols))
    n = len(rows)
    n_eff = n - null_n
    within = sum(abs(e) <= 0.25 for e in errs)
    concealed = sum(r["concealment"] <= 2.0 for r in rows if r["truth"])
    print(f"\ncases {n} ({n_eff} with effects, {null_n} null); correct top finding {correct}/{n} "
          f"= {100 * correct / n:.0f} %")
    print(f"effect cases: top finding is a true effect {sum(r['correct'] for r in rows if r['truth'])}/{n_eff}; "
          f"true effect top or declared indistinguishable with it {tie_ok}/{n_eff}")
    print(f"false findings on null cases: {null_false}/{null_n}")
    if errs:
        print(f"parameter recovery: {within}/{len(errs)} within +-25 %, median |error| "
              f"{100 * float(np.median(np.abs(errs))):.1f} %")
    _print_coverage(rows)
    _print_concealment(rows, n_eff, concealed)
    print(f"diagnosis time per case: median {float(np.median([r['seconds'] for r in rows])):.1f} s wall, "
          f"{float(np.median([r['cpu_seconds'] for r in rows])):.1f} s CPU (process time) "
          f"(total {time.monotonic() - t0:.0f} s, {args.jobs} job(s); load average at the end "
          f"{os.getloadavg()[0]:.1f})")
    failed = [r["name"] for r in rows if r.get("failure")]
    print(f"nominal refit 'could not fit' verdicts: {len(failed)}/{n}{': ' + ', '.join(failed) if failed else ''}")
    held = Counter(h for r in rows for h in r.get("held", []))
    if held:
        print("nominal parameters held at the rig value (undetermined): "
              + ", ".join(f"{k} in {v} case(s)" for k, v in held.most_common()))
    for name, why in manifest.get("not_excitable", {}).items():
        print(f"not excitable in this suite: {name}: {why}")
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
