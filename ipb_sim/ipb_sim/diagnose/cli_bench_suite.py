"""Write the concealed-effect benchmark suite of recordings (MCAP bags + manifest.json).

``ipb bench-suite OUT_DIR [--rig thesis] [--seed 0] [--only NAME ...]`` writes
every case of :mod:`ipb_sim.diagnose.suite` (each catalogue effect alone at
three sizes, pairs, null cases) and a ``manifest.json`` with the truth; score
it with ``benchmarks/diagnose_suite_score.py OUT_DIR``.  ``--closed-loop``
writes the closed-loop half instead (:mod:`ipb_control.suite_closed_loop`, found by entry point:
the ``upgraded`` rig balanced by the real LQR / PID / swing-up laws;
``--duration`` seconds per case).  The recordings appear in OUT_DIR only when the whole suite is
written (:class:`ipb_msgs.outputs.Outputs`); ``--only`` matching no case is an error.
"""
import sys

from ipb_msgs.arguments import number

#: Longest closed-loop case accepted [s] (the default is 20 s; a case is simulated at 500 Hz).
MAX_DURATION_S = 600.0


def add_arguments(parser):
    """Arguments of ``ipb bench-suite``."""
    parser.add_argument("out_dir", help="folder for the bags and manifest.json")
    parser.add_argument("--rig", default="thesis", help="rig preset or YAML (default: thesis)")
    parser.add_argument("--seed", type=number(0, integer=True), default=0, help="suite seed (default 0)")
    parser.add_argument("--only", nargs="+", metavar="TEXT", help="only cases whose name contains TEXT")
    parser.add_argument("--closed-loop", action="store_true",
                        help="the closed-loop half (controller in the loop, rig upgraded; --rig is ignored)")
    parser.add_argument("--duration", type=number(0, MAX_DURATION_S, low_open=True), default=20.0, help="closed-loop case length [s] (default 20)")


def main(args):
    """Write the suite; see the module docstring."""
    from ipb_msgs.errors import UsageError
    from ipb_msgs.outputs import Outputs
    from ipb_msgs.rig import load_rig
    from .suite import write_suite

    say = lambda m: print(m, file=sys.stderr, flush=True)  # noqa: E731
    with Outputs(inputs=[args.rig], directories=("out_dir",), labels={"out_dir": "OUT_DIR"},
                 out_dir=args.out_dir) as outs:
        if getattr(args, "closed_loop", False):
            from ipb_msgs.plugins import resolve

            from .errors import DiagnoseError
            # In ipb_control (it runs the laws; ipb_sim must not import ipb_control).
            write_closed = resolve("write_suite", {}, "ipb.closed_loop", DiagnoseError, "closed-loop suite")
            manifest = write_closed(outs.out_dir, args.seed, args.only, progress=say, duration=args.duration)
        else:
            load_rig(args.rig)
            manifest = write_suite(outs.out_dir, args.rig, args.seed, args.only, progress=say)
        if not manifest["cases"]:
            raise UsageError(f"--only {' '.join(args.only or [])}: no case matches (nothing written)")
    print(f"wrote {len(manifest['cases'])} recordings and manifest.json to {args.out_dir}")
    return 0
