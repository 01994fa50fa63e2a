"""The ``ipb`` command: ``ros2 run`` for pip-only machines plus ipb's tools.

Each subcommand lives in its own module (``add_arguments(parser)`` and
``main(args) -> int``; the module docstring's first line is its help) and is
imported only when used, so ``ipb --help`` stays fast and a tool whose
optional dependency is missing does not break the others.
"""
import argparse
import importlib
import sys

#: subcommand -> module; the owning package documents each in the README.
COMMANDS = {
    "run": "ipb_bringup.cli_run",
    "bringup": "ipb_bringup.cli_bringup",
    "simulate": "ipb_sim.cli_simulate",
    "bag": "ipb_bringup.cli_bag",
    "rig": "ipb_sim.cli_rig",
    "diagnose": "ipb_sim.diagnose.cli",
    "bench-suite": "ipb_sim.diagnose.cli_bench_suite",
    "feasibility": "ipb_control.cli_feasibility",
    "kpi": "ipb_control.cli_kpi",
    "render": "ipb_sim.camera.cli_render",
    "track": "ipb_vision.cli_track",
    "compare": "ipb_vision.cli_compare",
    "vision-calibrate": "ipb_vision.cli_calibrate",
    "daq-monitor": "ipb_daq.cli_daq_monitor",
    "view": "ipb_bringup.cli_view",
}


def _help_line(module_name):
    try:
        doc = importlib.import_module(module_name).__doc__ or ""
    except ImportError as exc:
        return f"(unavailable: {exc})"
    return doc.strip().splitlines()[0] if doc.strip() else ""


def build_parser(load_help=True):
    """The argparse parser with every available subcommand."""
    parser = argparse.ArgumentParser(prog="ipb", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name, module in COMMANDS.items():
        sub.add_parser(name, help=_help_line(module) if load_help else "", add_help=False)
    return parser


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        parser = build_parser()
        if argv and argv[0] not in ("-h", "--help"):
            print(f"ipb: error: unknown command {argv[0]!r} (see ipb --help)", file=sys.stderr)
            return 2
        parser.print_help()
        return 0
    module = importlib.import_module(COMMANDS[argv[0]])
    parser = argparse.ArgumentParser(prog=f"ipb {argv[0]}",
                                     description=(module.__doc__ or "").strip())
    module.add_arguments(parser)
    if getattr(module, "PASS_THROUGH", False):  # ipb run: everything after the node is its own
        split = 1 + getattr(module, "N_POSITIONAL", 2)
        args = parser.parse_args(argv[1:split])
        args.rest = argv[split:]
    else:
        args = parser.parse_args(argv[1:])
    try:
        return int(module.main(args) or 0)
    except KeyboardInterrupt:
        return 130


if __name__ == "__main__":
    sys.exit(main())
