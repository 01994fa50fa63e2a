"""Locate a sim-vs-real mismatch in a recording, name the missing physics, fit it.

``ipb diagnose REC.mcap [--rig RIG.yaml] [--json OUT.json] [--report DIR] [--rig-out IMPROVED.yaml]
[--discover | --no-discover] [--whole]``
refits the rig's nominal parameters on the first 70 % of the recording, tries
every catalogue effect (multiple-shooting prediction error), scores each on
the held-out 30 %, searches the residual for a term outside the catalogue
(:mod:`.discover`; by itself when the catalogue leaves more than 2x the
encoder noise, always with ``--discover``), and prints where the model
failed, what is missing and how much the improved model gains.  Exit 0 on success, 2 on bad input.

``ipb diagnose runs/*.mcap --out DIR [--workers N | --scheduler tcp://HOST:8786]`` diagnoses many
recordings (files, folders of them, or quoted globs) on Dask distributed, each into ``DIR/NAME/``,
skips those already complete in ``DIR`` and prints a summary table (:mod:`.batch`).

The outputs of one recording (JSON, report folder, improved rig) appear together, only when the
diagnosis succeeds (:class:`ipb_msgs.outputs.Outputs`): a failure or Ctrl-C leaves none of them,
except that Ctrl-C during the diagnosis writes the partial result, marked ``"complete": false``,
to ``--json``.
"""
import sys
from pathlib import Path

from .summary import summary_lines


def add_arguments(parser):
    """Arguments of ``ipb diagnose``."""
    parser.add_argument("bag", nargs="+", help="MCAP recording with /ipb/joint_states (and /ipb/motor/voltage); "
                        "several, a folder of them or a quoted glob with --out")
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
    parser.add_argument("--whole", action="store_true",
                        help="fit every candidate on all of a long recording (default: when the fit part is "
                             "longer than 60 s, candidates are tried on its 40 s stretch with the largest "
                             "nominal residual first, and only those with support there are fitted on all data)")
    parser.add_argument("--quiet", action="store_true", help="no progress lines")
    from .cli_batch import add_batch_arguments
    add_batch_arguments(parser)


def main(args, replay=None):
    """Run the diagnosis; see the module docstring.

    ``replay``: the closed-loop replay for the report (``ipb diagnose`` is
    :mod:`ipb_control.cli_diagnose`, which passes ``ipb_control``'s).
    """
    from ipb_msgs.errors import UsageError
    from ipb_msgs.outputs import Outputs

    from ipb_msgs.rig import load_rig

    if not 0.3 <= args.fit_fraction <= 0.9:
        raise UsageError("--fit-fraction must be between 0.3 and 0.9")
    say = (lambda msg: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr, flush=True))
    from .cli_batch import is_batch, run_batch
    if is_batch(args):
        return run_batch(args, say, replay)
    from .batch import diagnose_file, settings_of
    from .errors import DiagnosisInterrupted
    from .numbers import json_text
    bag_path = args.bag[0]
    rig_in_report = args.rig_out is None and args.report is not None
    outs = Outputs(inputs=[bag_path, args.rig], directories=("report",), make_parents=True,
                   json=args.json_out, report=args.report, rig_out=None if rig_in_report else args.rig_out)
    rig_out = str(Path(args.report) / "improved.yaml") if rig_in_report else args.rig_out
    try:
        with outs:
            rig = load_rig(args.rig)
            diag = diagnose_file(bag_path, rig, settings_of(args), say, replay)
            rec = diag.rec
            if outs.report:
                Path(outs.report).mkdir()
            if rig_out:
                diag.improved_rig.save(str(Path(outs.report) / "improved.yaml") if rig_in_report else outs.rig_out,
                                       header=f"improved by ipb diagnose from {rec.name}\n"
                                       f"{diag.result['fit']['verdict']}")
            if outs.json:
                Path(outs.json).write_text(json_text(diag.result))
            html_path = None
            if outs.report:
                from .report import write_report
                html_path = str(Path(args.report) / Path(write_report(diag, outs.report, rig_out)).name)
    except DiagnosisInterrupted as stop:  # the partial result, marked "complete": false
        if args.json_out:
            Path(args.json_out).write_text(json_text(stop.diagnosis.result))
            say(f"partial result ({stop.stage}) in {args.json_out}")
        raise
    for line in summary_lines(diag, rig_out, html_path):
        print(line)
    return 0
