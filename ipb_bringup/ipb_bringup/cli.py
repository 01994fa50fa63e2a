"""The ``ipb`` command: ``ros2 run`` for pip-only machines plus ipb's tools.

Each subcommand lives in its own module (``add_arguments(parser)`` and
``main(args) -> int``; the module docstring's first line is its help) and is
imported only when used, so ``ipb --help`` stays fast and a tool whose
optional dependency is missing does not break the others.

Bad input has one path: a tool raises an :class:`ipb_msgs.errors.IpbError`
subclass (or lets an ``OSError`` through) and :func:`main` prints
``ipb <tool>: error: <message>`` on one line and exits 2; no tool prints
its own error line or catches its own tuple of exception types.  Argument
errors (argparse's) are the same single line, without the usage text; Ctrl-C
is ``ipb <tool>: interrupted`` and exit status 130; other warnings (numpy's
RuntimeWarnings) are shown after a tool that succeeded and dropped after one
that failed, whose error line is then the whole story.
"""
import argparse
import importlib
import os
import sys
import warnings

from ipb_msgs.errors import IpbError
from ipb_msgs.finite import DataWarning

#: what the one handler turns into ``ipb <tool>: error: ...`` and exit status 2.
BAD_INPUT = (IpbError, OSError)

#: OpenCV's and FFmpeg's own log lines ("[ WARN:0@0.1] ...") would precede ours: silenced before import.
NATIVE_LOG_QUIET = {"OPENCV_LOG_LEVEL": "SILENT", "OPENCV_FFMPEG_LOGLEVEL": "-8"}


def quiet_native_logs():
    """Silence OpenCV's and FFmpeg's logging: by environment before cv2 is imported, by call after."""
    for name, value in NATIVE_LOG_QUIET.items():
        os.environ.setdefault(name, value)
    cv2 = sys.modules.get("cv2")
    logging = getattr(getattr(cv2, "utils", None), "logging", None)
    if logging is not None and hasattr(logging, "setLogLevel"):
        logging.setLogLevel(logging.LOG_LEVEL_SILENT)


class ArgumentError(IpbError, ValueError):
    """A command line argparse refused; ``prog`` is the (sub)command that refused it."""

    def __init__(self, prog, message):
        super().__init__(message)
        self.prog = prog


class OneLineParser(argparse.ArgumentParser):
    """``argparse.ArgumentParser`` whose errors raise :class:`ArgumentError` (no usage text, no exit)."""

    def error(self, message):
        raise ArgumentError(self.prog, message)


#: subcommand -> module; the owning package documents each in the README.
COMMANDS = {
    "run": "ipb_bringup.cli_run",
    "bringup": "ipb_bringup.cli_bringup",
    "simulate": "ipb_control.cli_simulate",
    "bag": "ipb_bringup.cli_bag",
    "rig": "ipb_sim.cli_rig",
    "diagnose": "ipb_control.cli_diagnose",
    "bench-suite": "ipb_control.cli_bench_suite",
    "feasibility": "ipb_control.cli_feasibility",
    "kpi": "ipb_control.cli_kpi",
    "render": "ipb_sim.camera.cli_render",
    "track": "ipb_vision.cli_track",
    "compare": "ipb_vision.cli_compare",
    "vision-calibrate": "ipb_vision.cli_calibrate",
    "daq-monitor": "ipb_daq.cli_daq_monitor",
    "bench": "ipb_daq.bench_check.cli",
    "identify": "ipb_sim.identify.cli",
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


def error_line(prog, exc):
    """The one-line message for a bad-input exception ``exc`` of tool ``prog``.

    An ``OSError`` names what failed and the file (``Permission denied:
    out.mcap``); every other message keeps its first line only.
    """
    if isinstance(exc, OSError) and exc.strerror:
        files = [f for f in (exc.filename, exc.filename2) if f is not None]
        text = (" -> ".join(map(str, files)) + ": " if files else "") + exc.strerror
    else:
        text = str(exc).strip() or type(exc).__name__
    return f"{prog}: error: {text.splitlines()[0]}"


def caused_by_interrupt(exc):
    """Whether ``exc`` was raised while a ``KeyboardInterrupt`` propagated (its context chain has one).

    Compiled code (a numba function) interrupted by Ctrl-C returns with the
    KeyboardInterrupt set, and Python raises ``SystemError`` on top of it.
    """
    seen = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return True
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return False


def run_tool(prog, module, args):
    """Run ``module.main(args)``; bad input becomes one line on stderr and exit status 2.

    A :class:`ipb_msgs.finite.DataWarning` (input repaired, e.g. NaN samples
    skipped) is printed as ``ipb <tool>: warning: ...``, once per message.
    """
    prog = getattr(args, "prog", None) or prog

    default_show = warnings.showwarning
    held = []

    def show(message, category, *rest, **kwargs):
        if issubclass(category, DataWarning):
            print(f"{prog}: warning: {message}", file=sys.stderr)
        else:
            held.append((message, category, *rest))

    with warnings.catch_warnings():
        warnings.simplefilter("default", DataWarning)
        warnings.showwarning = show
        try:
            code = int(module.main(args) or 0)
        except KeyboardInterrupt:
            print(f"{prog}: interrupted", file=sys.stderr)
            return 130
        except BAD_INPUT as exc:
            print(error_line(prog, exc), file=sys.stderr)
            return 2
        except Exception as exc:
            if not caused_by_interrupt(exc):
                raise
            print(f"{prog}: interrupted", file=sys.stderr)
            return 130
    for warning in held:
        default_show(*warning)
    return code


def main(argv=None):
    argv = list(sys.argv[1:] if argv is None else argv)
    try:
        return _dispatch(argv)
    except KeyboardInterrupt:  # Ctrl-C while a tool's modules are still being imported
        name = argv[0] if argv and argv[0] in COMMANDS else ""
        print(f"ipb{' ' + name if name else ''}: interrupted", file=sys.stderr)
        return 130


def _dispatch(argv):
    if not argv or argv[0] in ("-h", "--help") or argv[0] not in COMMANDS:
        parser = build_parser()
        if argv and argv[0] not in ("-h", "--help"):
            print(f"ipb: error: unknown command {argv[0]!r} (see ipb --help)", file=sys.stderr)
            return 2
        parser.print_help()
        return 0
    quiet_native_logs()
    module = importlib.import_module(COMMANDS[argv[0]])
    parser = OneLineParser(prog=f"ipb {argv[0]}", description=(module.__doc__ or "").strip())
    module.add_arguments(parser)
    try:
        if getattr(module, "PASS_THROUGH", False):  # ipb run: everything after the node is its own
            split = 1 + getattr(module, "N_POSITIONAL", 2)
            args = parser.parse_args(argv[1:split])
            args.rest = argv[split:]
        else:
            args = parser.parse_args(argv[1:])
    except ArgumentError as exc:
        print(error_line(exc.prog, exc), file=sys.stderr)
        return 2
    return run_tool(f"ipb {argv[0]}", module, args)


if __name__ == "__main__":
    sys.exit(main())
