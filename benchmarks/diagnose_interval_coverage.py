"""Coverage of the stated 95 % intervals, with and without the held parameters' part.

Usage::

    python benchmarks/diagnose_interval_coverage.py SUITE_DIR [--only TEXT ...] [--out rows.json] [--whole]
    python benchmarks/diagnose_interval_coverage.py --independent [--only NAME ...] [--out rows.json]

``SUITE_DIR`` is written by ``ipb bench-suite`` (open or closed loop; its nulls are
skipped: they have no true parameter); ``--independent`` diagnoses the cases of
``diagnose_independent.py`` instead.  Every finding's stderr is reported in two
parts (``stderr_parts`` of the JSON): the fit's (the Jacobian inflated for the
residual's correlation, which was the whole stderr before ``diagnose.intervals``)
and the held nominal parameters' rig tolerances.  The diagnosis is otherwise the
same, so one run gives the coverage of both: per true parameter whether
``|found - true| <= 1.96 stderr`` with the fit's part alone and with both.  The
concealment measures of ``diagnose_suite_score.py`` are not computed.
"""
import argparse
import json
import math
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))


def _suite_cases(folder, only):
    from ipb_msgs.rig import load_rig
    from ipb_sim.diagnose.data import load_bag_recording
    man = json.loads((Path(folder) / "manifest.json").read_text())
    rig = load_rig(man["rig"])
    for entry in man["cases"]:
        if not entry["effects"] or (only and not any(o in entry["name"] for o in only)):
            continue
        truth = {e["name"]: {k: v for k, v in e.items() if k != "name"} for e in entry["effects"]}
        yield entry["name"], (lambda e=entry: load_bag_recording(Path(folder) / e["bag"])), rig, truth


def _independent_cases(only):
    from diagnose_independent import CASES, _rig, make_recording
    from ipb_sim.diagnose.data import uniform_recording
    for name in CASES:
        if only and not any(o in name for o in only):
            continue
        t, q, u, truth, bench = make_recording(name)
        if not truth or "pendulum_encoder_slip" in truth:  # slips are scored per event there
            continue
        yield name, (lambda t=t, q=q, u=u, n=name: uniform_recording(t, q, t, u, name=n)), _rig(bench), truth


def score_case(name, load, rig, truth, whole=False):
    """Rows ``{case, parameter, truth, found, stderr_fit, stderr_held, inside_fit, inside}``."""
    from ipb_sim.diagnose.pipeline import diagnose
    c0 = time.process_time()
    res = diagnose(load(), rig, whole=whole).result
    rows = []
    found = {f["effect"]: f for f in res["findings"]}
    for effect, params in truth.items():
        for key, true in params.items():
            f = found.get(effect)
            row = {"case": name, "parameter": f"{effect}.{key}", "truth": true, "found": None}
            if f is not None and key in f["parameters"] and "stderr_parts" in f:
                value = f["parameters"][key]
                fit_se, held_se = f["stderr_parts"]["fit"][key], f["stderr_parts"]["held"][key]
                row.update(found=value, stderr_fit=fit_se, stderr_held=held_se,
                           inside_fit=abs(value - true) <= 1.96 * fit_se,
                           inside=abs(value - true) <= 1.96 * math.hypot(fit_se, held_se))
            rows.append(row)
    held = sorted(res["fit"]["nominal"].get("held", {}))
    return rows, {"case": name, "findings": sorted(found), "held": held, "cpu_s": time.process_time() - c0}


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("suite_dir", nargs="?")
    parser.add_argument("--independent", action="store_true", help="the independent generator's cases")
    parser.add_argument("--only", nargs="+", help="only cases whose name contains one of these")
    parser.add_argument("--out", help="write the rows JSON here")
    parser.add_argument("--whole", action="store_true",
                        help="every candidate on all data (ipb diagnose --whole: no stretch on long recordings)")
    args = parser.parse_args(argv)
    if not args.independent and not args.suite_dir:
        parser.error("give SUITE_DIR or --independent")
    cases = _independent_cases(args.only) if args.independent else _suite_cases(args.suite_dir, args.only)
    rows, cases_out = [], []
    for name, load, rig, truth in cases:
        got, case = score_case(name, load, rig, truth, args.whole)
        rows += got
        cases_out.append(case)
        for r in got:
            if r["found"] is None:
                print(f"{name}: {r['parameter']} not found", flush=True)
                continue
            z_fit = (r["found"] - r["truth"]) / r["stderr_fit"] if r["stderr_fit"] else math.inf
            z = (r["found"] - r["truth"]) / math.hypot(r["stderr_fit"], r["stderr_held"]) \
                if r["stderr_fit"] or r["stderr_held"] else math.inf
            print(f"{name}: {r['parameter']} true {r['truth']:.4g} found {r['found']:.4g} "
                  f"({100 * (r['found'] / r['truth'] - 1):+.2f} %), z fit only {z_fit:+.2f}, "
                  f"with held {z:+.2f}; held {','.join(case['held']) or '-'} ({case['cpu_s']:.0f} s CPU)", flush=True)
        if args.out:
            Path(args.out).write_text(json.dumps({"rows": rows, "cases": cases_out}, indent=1))
    scored = [r for r in rows if r["found"] is not None]
    print(f"95 % intervals holding the truth: fit part alone {sum(r['inside_fit'] for r in scored)}/{len(scored)}, "
          f"with the held parameters' part {sum(r['inside'] for r in scored)}/{len(scored)} "
          f"(parameters not found: {len(rows) - len(scored)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
