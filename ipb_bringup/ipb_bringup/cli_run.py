"""Run a package's node like ``ros2 run <pkg> <node> [--ros-args ...]``.

The executable is the package's console-script entry point of that name (the
same one colcon installs into ``lib/<pkg>``).  DDS is put on loopback first
(see ipb_msgs.dds; ``IPB_DDS_PROFILE=off`` to disable).
"""
import sys
from importlib import metadata

from ipb_msgs.dds import apply_loopback_env
from ipb_msgs.errors import UsageError

PASS_THROUGH = True


def add_arguments(parser):
    parser.add_argument("package", help="package name, e.g. ipb_sim")
    parser.add_argument("executable", nargs="?", help="node executable, e.g. plant")


def executables(package):
    """``{name: entry point}`` of a package's console scripts."""
    try:
        dist = metadata.distribution(package)
    except metadata.PackageNotFoundError:
        return None
    return {ep.name: ep for ep in dist.entry_points if ep.group == "console_scripts"}


def main(args):
    if not args.package.strip():
        raise UsageError("the package name is empty (e.g. ipb run ipb_sim plant)")
    found = executables(args.package)
    if found is None:
        raise UsageError(f"package {args.package!r} not found")
    if not args.executable or args.executable not in found:
        what = f"no executable {args.executable!r} in" if args.executable else "executables of"
        raise UsageError(f"{what} {args.package}: {', '.join(sorted(found)) or 'none'}")
    apply_loopback_env()
    sys.argv = [f"{args.package}/{args.executable}", *args.rest]
    return found[args.executable].load()() or 0
