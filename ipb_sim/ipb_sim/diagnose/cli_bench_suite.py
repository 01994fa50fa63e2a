"""Write the concealed-effect benchmark suite of recordings (MCAP bags + manifest.json).

``ipb bench-suite OUT_DIR [--rig thesis] [--seed 0] [--only NAME ...]`` writes
every case of :mod:`ipb_sim.diagnose.suite` (each catalogue effect alone at
three sizes, pairs, null cases) and a ``manifest.json`` with the truth; score
it with ``benchmarks/diagnose_suite_score.py OUT_DIR``.  The command is
:mod:`ipb_control.cli_bench_suite`, which adds ``--closed-loop`` (the
closed-loop half, :mod:`ipb_control.suite_closed_loop`: it runs the laws, and
``ipb_sim`` never imports ``ipb_control``).  The recordings appear in OUT_DIR
only when the whole suite is written (:class:`ipb_msgs.outputs.Outputs`);
``--only`` matching no case is an error.
"""
import sys

from ipb_msgs.arguments import number


def add_arguments(parser):
    """Arguments of the open-loop half of ``ipb bench-suite``."""
    parser.add_argument("out_dir", help="folder for the bags and manifest.json")
    parser.add_argument("--rig", default="thesis", help="rig preset or YAML (default: thesis)")
    parser.add_argument("--seed", type=number(0, integer=True), default=0, help="suite seed (default 0)")
    parser.add_argument("--only", nargs="+", metavar="TEXT", help="only cases whose name contains TEXT")


def progress(message):
    """The suite writers' progress lines (stderr)."""
    print(message, file=sys.stderr, flush=True)


def write(args, writer, inputs=()):
    """Run ``writer(out_dir) -> manifest`` into a temporary folder that becomes OUT_DIR on success."""
    from ipb_msgs.errors import UsageError
    from ipb_msgs.outputs import Outputs

    with Outputs(inputs=list(inputs), directories=("out_dir",), labels={"out_dir": "OUT_DIR"},
                 out_dir=args.out_dir) as outs:
        manifest = writer(outs.out_dir)
        if not manifest["cases"]:
            raise UsageError(f"--only {' '.join(args.only or [])}: no case matches (nothing written)")
    print(f"wrote {len(manifest['cases'])} recordings and manifest.json to {args.out_dir}")
    return 0


def main(args):
    """Write the open-loop suite; see the module docstring."""
    from ipb_msgs.rig import load_rig
    from .suite import write_suite

    load_rig(args.rig)
    return write(args, lambda out_dir: write_suite(out_dir, args.rig, args.seed, args.only, progress=progress,
                                                   duration=getattr(args, "duration", None)),
                 inputs=[args.rig])
