"""Write the concealed-effect benchmark suite of recordings (MCAP bags + manifest.json).

``ipb bench-suite OUT_DIR [--rig thesis] [--seed 0] [--only NAME ...]`` writes
every case of :mod:`ipb_sim.diagnose.suite` (each catalogue effect alone at
three sizes, pairs, null cases) and a ``manifest.json`` with the truth; score
it with ``benchmarks/diagnose_suite_score.py OUT_DIR``.  The command is
:mod:`ipb_control.cli_bench_suite`, which adds ``--closed-loop`` (the
closed-loop half, :mod:`ipb_control.suite_closed_loop`: it runs the laws, and
``ipb_sim`` never imports ``ipb_control``).
"""
import sys


def add_arguments(parser):
    """Arguments of the open-loop half of ``ipb bench-suite``."""
    parser.add_argument("out_dir", help="folder for the bags and manifest.json")
    parser.add_argument("--rig", default="thesis", help="rig preset or YAML (default: thesis)")
    parser.add_argument("--seed", type=int, default=0, help="suite seed (default 0)")
    parser.add_argument("--only", nargs="+", metavar="TEXT", help="only cases whose name contains TEXT")


def progress(message):
    """The suite writers' progress lines (stderr)."""
    print(message, file=sys.stderr, flush=True)


def report(manifest, out_dir):
    """The one line on stdout after a suite was written."""
    print(f"wrote {len(manifest['cases'])} recordings and manifest.json to {out_dir}")
    return 0


def main(args):
    """Write the open-loop suite; see the module docstring."""
    from ipb_msgs.rig import load_rig
    from .suite import write_suite

    load_rig(args.rig)
    return report(write_suite(args.out_dir, args.rig, args.seed, args.only, progress=progress), args.out_dir)
