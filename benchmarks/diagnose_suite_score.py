"""Score ``ipb diagnose`` on the concealed-effect suite: confusion table and parameter recovery.

Usage::

    python benchmarks/diagnose_suite_score.py SUITE_DIR [--jobs 2] [--out results.json]

``SUITE_DIR`` is written by ``ipb bench-suite SUITE_DIR`` (generated here if it
has no manifest).  For every case it runs the diagnosis in-process, then
prints per case: the truth, the top finding, whether it is correct, both
concealment measures of :mod:`ipb_sim.diagnose.concealment` (1: nominal-refit
residual RMS over the encoder quantisation RMS, worst signal, concealed when
<= 2; 2: the effect's aggregates from the data and from an open-loop run of the
refit nominal model, as |difference| / its standard error, concealed when every
one is <= 2), which criterion conceals the case, and the
relative error of each recovered parameter (for encoder slip: of the slip
that happened in the fit part, ``min(events, reversals)`` slips and their
total offset, since slips at reversals that never happen cannot be seen); then the confusion table (true
effect vs top finding, nulls included), the share of correct top findings,
false findings on nulls and the parameter errors.  Nothing here is tuned per
case: every case runs the same ``diagnose`` with default settings.
"""
import argparse
import json
import math
import sys
import time
from collections import Counter, defaultdict
from multiprocessing import get_context
from pathlib import Path

import numpy as np


def _run_case(args):
    folder, entry, rig_name = args
    from ipb_sim.diagnose.data import load_bag_recording
    from ipb_sim.diagnose.pipeline import diagnose
    from ipb_msgs.rig import load_rig
    rig = load_rig(rig_name)
    t0 = time.monotonic()
    rec = load_bag_recording(Path(folder) / entry["bag"])
    diag = diagnose(rec, rig)
    res = diag.result
    from ipb_sim.diagnose.concealment import concealment
    from ipb_sim.effects import cart_reversal_times
    fit_reversals = int(cart_reversal_times(rec.t[:diag.cut], rec.q[:diag.cut, 0]).size)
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
            "seconds": time.monotonic() - t0}


def _realised_slip(spec, n_rev):
    """Encoder slip as it happened in the fit part: slipping reversals and total offset [rad]."""
    events = min(int(spec["events"]), n_rev)
    return {"events": float(events), "offset": spec["offset"] / spec["events"] * events if spec["events"] else 0.0}


def _param_errors(row):
    errs = {}
    for spec in row["truth_params"]:
        name = spec["name"]
        if name not in row["found_params"]:
            continue
        found = row["found_params"][name]
        if name == "pendulum_encoder_slip":
            # Only the reversals inside the fit part can be identified: compare what happened there.
            spec = {"name": name, **_realised_slip(spec, row["fit_reversals"])}
            found = _realised_slip(found, row["fit_reversals"])
        for key, true in spec.items():
            if key == "name" or true == 0:
                continue
            got = found.get(key)
            if got is not None:
                errs[f"{name}.{key}"] = (got - true) / abs(true)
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


def _print_concealment(rows, n_eff, concealed):
    eff = [r for r in rows if r["truth"]]
    by_agg = [r for r in eff if r["concealment_detail"]["aggregate_concealed"]]
    either = [r for r in eff if r["concealment_detail"]["concealed_by"]]
    ratios = [r["concealment"] for r in eff]
    print(f"concealment: by the residual criterion (refit RMS <= 2x quantisation) {concealed}/{n_eff}; "
          f"by the aggregate criterion {len(by_agg)}/{n_eff}; by at least one {len(either)}/{n_eff}")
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
        print(f"  NOT concealed by either criterion: {', '.join(missed)}")


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("suite_dir")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--out", help="write per-case results JSON here")
    parser.add_argument("--only", nargs="+", help="only cases whose name contains one of these")
    args = parser.parse_args(argv)
    folder = Path(args.suite_dir)
    if not (folder / "manifest.json").exists():
        from ipb_sim.diagnose.suite import write_suite
        print(f"generating the suite in {folder} ...", file=sys.stderr)
        write_suite(folder)
    manifest = json.loads((folder / "manifest.json").read_text())
    cases = [c for c in manifest["cases"] if not args.only or any(o in c["name"] for o in args.only)]
    jobs = [(str(folder), c, manifest["rig"]) for c in cases]
    rows = []
    t0 = time.monotonic()
    if args.jobs > 1:
        with get_context("spawn").Pool(args.jobs) as pool:
            for row in pool.imap(_run_case, jobs):
                rows.append(row)
                print(f"  {row['name']}: {row['findings'] or 'none'} ({row['seconds']:.0f} s)", file=sys.stderr)
    else:
        for job in jobs:
            rows.append(_run_case(job))
            print(f"  {rows[-1]['name']}: {rows[-1]['findings'] or 'none'} ({rows[-1]['seconds']:.0f} s)",
                  file=sys.stderr)
    confusion, correct, tie_ok, null_false, null_n, errs = _score(rows)
    print(f"{'case':52s} {'resid':>5s} {'aggr z':>6s} {'by':9s} {'top finding':26s} ok  parameter errors")
    for row in rows:
        top = row["findings"][0] if row["findings"] else "(none)"
        perr = ", ".join(f"{k.split('.')[-1]} {100 * v:+.0f} %" for k, v in row["param_errors"].items())
        c = row["concealment_detail"]
        zmax = max((a["z"] for a in c["aggregates"]), default=math.nan)
        by = "+".join(b[:5] for b in c["concealed_by"]) or ("-" if row["truth"] else "(null)")
        print(f"{row['name']:52s} {c['residual_ratio']:5.2f} {zmax:6.2f} {by:9s} {top:26s} "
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
    _print_concealment(rows, n_eff, concealed)
    print(f"diagnosis time per case: median {float(np.median([r['seconds'] for r in rows])):.1f} s "
          f"(total {time.monotonic() - t0:.0f} s, {args.jobs} job(s))")
    if args.out:
        Path(args.out).write_text(json.dumps(rows, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
