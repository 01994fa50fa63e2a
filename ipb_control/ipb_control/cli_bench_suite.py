"""Write the concealed-effect benchmark suite of recordings (MCAP bags + manifest.json).

``ipb bench-suite OUT_DIR`` writes the open-loop half
(:mod:`ipb_sim.diagnose.cli_bench_suite`); ``--closed-loop`` writes the
closed-loop half instead (:mod:`ipb_control.suite_closed_loop`: the
``upgraded`` rig balanced by the real LQR / PID / swing-up laws; ``--rig`` is
ignored); ``--duration`` sets every case's length in either half.  It lives here, above both halves,
because only ``ipb_control`` may import both.
"""
from ipb_msgs.arguments import number
from ipb_sim.diagnose import cli_bench_suite as open_loop

#: Longest case accepted [s] (the defaults are 24 s open loop, 20 s closed loop; a case is simulated at 500 Hz).
MAX_DURATION_S = 600.0


def add_arguments(parser):
    """Arguments of ``ipb bench-suite``."""
    open_loop.add_arguments(parser)
    parser.add_argument("--closed-loop", action="store_true",
                        help="the closed-loop half (controller in the loop, rig upgraded; --rig is ignored)")
    parser.add_argument("--duration", type=number(0, MAX_DURATION_S, low_open=True),
                        help="length of every case [s] (default: 24 open loop, 20 closed loop)")


def main(args):
    """Write the suite; see the module docstring."""
    if not args.closed_loop:
        return open_loop.main(args)
    from .suite_closed_loop import write_suite

    duration = 20.0 if args.duration is None else args.duration
    return open_loop.write(args, lambda out_dir: write_suite(out_dir, args.seed, args.only, progress=open_loop.progress,
                                                             duration=duration))
