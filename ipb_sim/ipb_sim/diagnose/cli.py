"""Locate a sim-vs-real mismatch in a recording, name the missing physics, fit it.

``ipb diagnose REC.mcap [--rig RIG.yaml] [--json OUT.json] [--report DIR] [--rig-out IMPROVED.yaml]
[--discover | --no-discover]``
refits the rig's nominal parameters on the first 70 % of the recording, tries
every catalogue effect (multiple-shooting prediction error), scores each on
the held-out 30 %, searches the residual for a term outside the catalogue
(:mod:`.discover`; by itself when the catalogue leaves more than 2x the
encoder noise, always with ``--discover``), and prints where the model
failed, what is missing and how much the improved model gains.  Exit 0 on success, 2 on bad input.
The outputs (JSON, report folder, improved rig) appear together, only when the diagnosis succeeds
(:class:`ipb_msgs.outputs.Outputs`): a failure or Ctrl-C leaves none of them.
"""
import json
import sys
from pathlib import Path


def add_arguments(parser):
    """Arguments of ``ipb diagnose``."""
    parser.add_argument("bag", help="MCAP recording with /ipb/joint_states (and /ipb/motor/voltage)")
    parser.add_argument("--rig", default="thesis", help="rig preset name or YAML (default: thesis)")
    parser.add_argument("--json", dest="json_out", metavar="OUT.json", help="write the JSON result here")
    parser.add_argument("--report", metavar="DIR", help="write an HTML report with plots into DIR")
    parser.add_argument("--rig-out", metavar="IMPROVED.yaml",
                        help="write the improved rig here (default: DIR/improved.yaml with --report)")
    parser.add_argument("--effects", nargs="+", metavar="NAME", help="only try these effects")
    parser.add_argument("--fit-fraction", type=float, default=0.7,
                        help="share of the recording used for fitting (default 0.7)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--discover", dest="discover", action="store_true", default=None,
                       help="always search the residual for a term outside the catalogue (default: only "
                            "when the catalogue leaves a significant residual)")
    group.add_argument("--no-discover", dest="discover", action="store_false", help="never search for terms")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")


def main(args):
    """Run the diagnosis; see the module docstring."""
    from ipb_msgs.errors import UsageError
    from ipb_msgs.outputs import Outputs

    from ipb_msgs.rig import load_rig
    from .data import load_bag_recording

    if not 0.3 <= args.fit_fraction <= 0.9:
        raise UsageError("--fit-fraction must be between 0.3 and 0.9")
    rig_in_report = args.rig_out is None and args.report is not None
    outs = Outputs(inputs=[args.bag, args.rig], directories=("report",), make_parents=True,
                   json=args.json_out, report=args.report, rig_out=None if rig_in_report else args.rig_out)
    rig_out = str(Path(args.report) / "improved.yaml") if rig_in_report else args.rig_out
    say = (lambda msg: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    with outs:
        rig = load_rig(args.rig)
        needs_input = rig.actuator is not None and not rig.cart_fixed
        rec = load_bag_recording(args.bag, needs_input=needs_input)
        from .pipeline import diagnose
        diag = diagnose(rec, rig, progress=say, fit_fraction=args.fit_fraction, effects=args.effects,
                        discover=args.discover)
        if outs.report:
            Path(outs.report).mkdir()
        if rig_out:
            diag.improved_rig.save(str(Path(outs.report) / "improved.yaml") if rig_in_report else outs.rig_out,
                                   header=f"improved by ipb diagnose from {rec.name}\n"
                                   f"{diag.result['fit']['verdict']}")
        if outs.json:
            Path(outs.json).write_text(json.dumps(diag.result, indent=2))
        html_path = None
        if outs.report:
            from .report import write_report
            html_path = str(Path(args.report) / Path(write_report(diag, outs.report, rig_out)).name)
    for line in summary_lines(diag, rig_out, html_path):
        print(line)
    return 0


def summary_lines(diag, rig_out=None, html_path=None):
    """The terminal summary: where, what, the improved model, the held-out gain."""
    from .localise import describe
    from .refit import fmt_rms
    res = diag.result
    fit = res["fit"]
    lines = ["WHERE the nominal model (after its refit) fails:"]
    where = describe(res["mismatch"]["windows"], res["mismatch"]["regions"])
    lines += where or ["  nowhere in particular (residual spread evenly)"]
    lines.append(f"  nominal refit: {fmt_rms(fit['nominal']['rms'])} "
                 f"(encoder quantisation {fmt_rms(fit['nominal']['noise_rms'])})")
    lines.append("WHAT is missing:")
    if not res["findings"] and not res.get("discovered"):
        lines.append(f"  nothing found: {fit['verdict']}")
    for k, f in enumerate(res["findings"], 1):
        lines.append(f"  {k}. {f['effect']}: {f['summary']}")
    for k, d in enumerate(res.get("discovered", []), 1):
        lines.append(f"  outside the catalogue {k}. term on the {d['on']}: {d['summary']}")
    disc = fit.get("discovery", {})
    if disc.get("ran") and not res.get("discovered"):
        lines.append(f"  term search: {disc['verdict']}")
    for tie in fit["separating_experiments"]:
        lines.append(f"  {tie['effects'][0]} and {tie['effects'][1]} are indistinguishable on this "
                     f"recording; to separate them: {tie['experiment']}")
    hold = fit["holdout"]
    t0 = float(diag.rec.t[0])
    lines.append(f"FIT on held-out data ({hold['start'] - t0:.1f} .. {hold['end'] - t0:.1f} s from the start): nominal "
                 f"{fmt_rms(hold['nominal_rms'])} -> improved {fmt_rms(hold['improved_rms'])} "
                 f"({-100 * hold['improvement']:+.1f} % weighted squared error)")
    if rig_out:
        lines.append(f"improved rig: {rig_out}")
    if html_path:
        lines.append(f"report: {html_path}")
    lines.append(f"({fit['seconds']:.1f} s)")
    return lines
