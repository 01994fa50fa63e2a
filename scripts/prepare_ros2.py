"""Install the ``ros2`` command and ``ros2 launch`` into this venv from ../shared/ros2 (pip-only machines).

The PyPI wheels of ROS 2 Jazzy bring rclpy and the messages, not the
command-line tools.  ``../shared/ros2`` (beside the repository, or beside
its parent for a worktree; ``IPB_ROS2_SOURCES`` overrides) holds their
unmodified Jazzy sources; its README says how to use them:

1. ``pip install --no-deps`` of the pure-Python packages (ros2cli and its
   verbs, rosidl_runtime_py, launch, launch_xml, launch_yaml, launch_ros,
   ros2launch);
2. the Python half of ``composition_interfaces`` (which launch_ros imports
   and which has no wheel), generated from its three ``.srv`` files by the
   wheels' own ``rosidl_generator_py`` (``GeneratePython('py').generate``,
   no CMake), put into a ``composition_interfaces`` package in site-packages.

Idempotent: a stamp keyed by the archives' hash skips work already done.
Without the sources it says so and exits 0 (a stock ROS install ships all
of this).  ``scripts/setup.sh`` runs it.

    python scripts/prepare_ros2.py [--sources DIR]
"""
import argparse
import contextlib
import hashlib
import io
import os
import shutil
import subprocess
import sys
import sysconfig
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARCHIVES = ("ros2cli-jazzy.tar.gz", "rosidl_runtime_py-jazzy.tar.gz", "launch-jazzy.tar.gz",
            "composition_interfaces-jazzy.tar.gz")
#: the pip-installable folders inside the archives, dependencies first
PACKAGES = ("rosidl_runtime_py", "ros2cli/ros2cli", "ros2cli/ros2pkg", "ros2cli/ros2run", "ros2cli/ros2topic",
            "ros2cli/ros2node", "ros2cli/ros2param", "ros2cli/ros2service", "launch/launch",
            "launch/launch_xml", "launch/launch_yaml", "launch_ros/launch_ros", "launch_ros/ros2launch")
STAMP = Path(sys.prefix) / ".ipb-ros2-stamp"


def sources(explicit=None):
    """The folder holding the archives, or None."""
    env = explicit or os.environ.get("IPB_ROS2_SOURCES")
    candidates = [Path(env)] if env else [ROOT.parent / "shared" / "ros2", ROOT.parent.parent / "shared" / "ros2"]
    return next((c for c in candidates if all((c / a).is_file() for a in ARCHIVES)), None)


def generate_composition_interfaces(src, site):
    """The Python half of composition_interfaces from ``src`` (its sources) into ``site``."""
    from rosidl_generator_py.cli import GeneratePython

    prefix = Path(sys.prefix)
    os.environ["AMENT_PREFIX_PATH"] = os.pathsep.join(
        [str(prefix)] + [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p])
    out = Path(tempfile.mkdtemp(prefix="ipb_ci_"))
    try:
        files = sorted(f"{src}:srv/{p.name}" for p in (src / "srv").glob("*.srv"))
        chatter = io.StringIO()  # "Reading input file", duplicate entry points: shown only on failure
        try:
            with contextlib.redirect_stdout(chatter), contextlib.redirect_stderr(chatter):
                GeneratePython("py").generate("composition_interfaces", files, [str(prefix / "share")], out)
        except Exception:
            sys.stderr.write(chatter.getvalue())
            raise
        generated = out / "composition_interfaces"
        if not (generated / "srv").is_dir():  # generators differ in whether they add the package folder
            generated = out
        target = site / "composition_interfaces"
        shutil.rmtree(target, ignore_errors=True)
        (target / "srv").mkdir(parents=True)
        for py in (generated / "srv").glob("*.py"):
            shutil.copy2(py, target / "srv" / py.name)
        (target / "__init__.py").touch()
        if not (target / "srv" / "__init__.py").is_file():
            raise RuntimeError(f"rosidl_generator_py wrote no srv/__init__.py under {generated}")
    finally:
        shutil.rmtree(out, ignore_errors=True)
    # the ament index entry a stock install has (ros2 interface list, get_package_share_directory)
    index = prefix / "share" / "ament_index" / "resource_index" / "packages"
    index.mkdir(parents=True, exist_ok=True)
    (index / "composition_interfaces").touch()
    share = prefix / "share" / "composition_interfaces"
    (share / "srv").mkdir(parents=True, exist_ok=True)
    shutil.copy2(src / "package.xml", share / "package.xml")
    for srv in (src / "srv").glob("*.srv"):
        shutil.copy2(srv, share / "srv" / srv.name)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sources", help="folder of the archives (default ../shared/ros2)")
    args = ap.parse_args(argv)
    src = sources(args.sources)
    if src is None:
        print("ipb setup: no ../shared/ros2 sources: the ros2 command and ros2 launch tests will skip")
        return 0
    digest = hashlib.sha256(b"".join((src / a).read_bytes() for a in ARCHIVES)).hexdigest()
    if STAMP.is_file() and STAMP.read_text().strip() == digest:
        return 0
    print(f"ipb setup: installing ros2cli and ros2 launch from {src}")
    site = Path(sysconfig.get_paths()["purelib"])
    with tempfile.TemporaryDirectory(prefix="ipb_ros2_") as tmp:
        for archive in ARCHIVES:
            with tarfile.open(src / archive) as tar:
                tar.extractall(tmp, filter="data")
        subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                        *(str(Path(tmp) / p) for p in PACKAGES)], check=True)
        generate_composition_interfaces(Path(tmp) / "composition_interfaces", site)
    subprocess.run([sys.executable, "-c", "import launch_ros.actions, composition_interfaces.srv"], check=True)
    STAMP.write_text(digest + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
