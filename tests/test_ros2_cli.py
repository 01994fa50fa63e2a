"""The real ``ros2`` command against a colcon workspace of our packages, as a ROS user drives it.

The ros2cli / rosidl_runtime_py sources (Jazzy, pure Python) come from ``../shared/ros2``
(beside the repository, or beside its parent for a worktree; ``IPB_ROS2_SOURCES`` overrides);
without them the test is skipped.  They are pip-installed once into a target directory
kept in the venv (keyed by the archives' hash), and the six packages are ``colcon build``-t
into an install tree once per session; every command then runs with that tree on
``AMENT_PREFIX_PATH``/``PYTHONPATH`` exactly as after ``source install/setup.bash``.
``ros2 launch`` (launch_ros needs composition_interfaces, which has no wheel) is prepared by
scripts/setup.sh (scripts/prepare_ros2.py) and tested in test_bringup_ros2_launch.py.
"""
import hashlib
import os
import shutil
import signal
import subprocess
import sys
import tarfile
import time
from importlib import metadata
from pathlib import Path

import pytest

from conftest import spin_until

pytestmark = pytest.mark.ros

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("ipb_msgs", "ipb_sim", "ipb_control", "ipb_daq", "ipb_vision", "ipb_bringup")
CLI_PACKAGES = ("rosidl_runtime_py", "ros2cli/ros2cli", "ros2cli/ros2pkg", "ros2cli/ros2run",
                "ros2cli/ros2topic", "ros2cli/ros2node", "ros2cli/ros2param", "ros2cli/ros2service")


def _sources():
    env = os.environ.get("IPB_ROS2_SOURCES")
    candidates = [Path(env)] if env else [ROOT.parent / "shared" / "ros2", ROOT.parent.parent / "shared" / "ros2"]
    return next((c for c in candidates if (c / "ros2cli-jazzy.tar.gz").is_file()), None)


@pytest.fixture(scope="session")
def ros2(tmp_path_factory, ros_env):
    """Environment in which ``ros2`` and our colcon install tree work (built once per session)."""
    src = _sources()
    if src is None:
        pytest.skip("the ros2cli sources are not in ../shared/ros2 (CI has them; IPB_ROS2_SOURCES=DIR)")
    if shutil.which("colcon", path=str(Path(sys.executable).parent)) is None:
        pytest.skip("colcon is not installed in this venv (scripts/setup.sh installs requirements-test.txt)")
    base = tmp_path_factory.mktemp("ros2cli")
    archives = [src / a for a in ("ros2cli-jazzy.tar.gz", "rosidl_runtime_py-jazzy.tar.gz")]
    # The installed CLI depends only on the archives: kept in the venv across sessions.
    digest = hashlib.sha256(b"".join(a.read_bytes() for a in archives)).hexdigest()[:16]
    site = Path(sys.prefix) / "ipb-ros2cli" / digest
    if not (site / "bin" / "ros2").is_file():
        for archive in archives:
            with tarfile.open(archive) as tar:
                tar.extractall(base, filter="data")
        partial = site.with_name(digest + ".partial")
        shutil.rmtree(partial, ignore_errors=True)
        subprocess.run([sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-build-isolation",
                        "--target", str(partial), *(str(base / p) for p in CLI_PACKAGES)],
                       check=True, capture_output=True, timeout=600)
        partial.rename(site)
    ws = base / "ws"
    (ws / "src").mkdir(parents=True)
    for pkg in PACKAGES:
        (ws / "src" / pkg).symlink_to(ROOT / pkg)
    env = dict(ros_env, PATH=f"{site / 'bin'}{os.pathsep}{Path(sys.executable).parent}{os.pathsep}"
               f"{os.environ.get('PATH', '')}")
    subprocess.run(["colcon", "build", "--base-paths", "src", "--build-base", str(base / "build"),
                    "--install-base", str(base / "install"), "--event-handlers", "console_direct-"],
                   cwd=ws, env=env, check=True, capture_output=True, timeout=900)
    install = base / "install"
    env["AMENT_PREFIX_PATH"] = os.pathsep.join([sys.prefix] + [str(install / p) for p in PACKAGES])
    env["PYTHONPATH"] = os.pathsep.join(
        [str(site)] + [str(install / p / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
                           / "site-packages") for p in PACKAGES])
    return env


def ros2_cmd(env, *args, timeout=60, attempts=5):
    """``ros2 ARGS``; retried while it does not find the node yet (--no-daemon discovers anew)."""
    for _ in range(attempts):
        res = subprocess.run(["ros2", *map(str, args)], env=env, capture_output=True, text=True,
                             timeout=timeout)
        if "Node not found" not in res.stdout + res.stderr:
            break
    return res


class Running:
    """``ros2 run`` processes (own process groups; SIGINT then SIGKILL on exit)."""

    def __init__(self, env, log_dir):
        self.env, self.log_dir, self.procs = env, log_dir, []

    def start(self, pkg, exe, *ros_args):
        log = open(self.log_dir / f"{pkg}_{exe}_{len(self.procs)}.log", "w")
        cmd = ["ros2", "run", pkg, exe] + (["--ros-args", *ros_args] if ros_args else [])
        self.procs.append((subprocess.Popen(cmd, env=self.env, stdout=log, stderr=subprocess.STDOUT,
                                            start_new_session=True), log))

    def stop(self):
        for sig in (signal.SIGINT, signal.SIGKILL):
            for p, _ in self.procs:
                if p.poll() is None:
                    os.killpg(p.pid, sig)
            end = time.monotonic() + 10
            while time.monotonic() < end and any(p.poll() is None for p, _ in self.procs):
                time.sleep(0.1)
        for p, log in self.procs:
            p.wait(timeout=5)
            log.close()
            # shown by pytest only when the test fails: what each node said last
            print(f"== {Path(log.name).name} (exit {p.returncode})", *Path(log.name).read_text().splitlines()[-8:],
                  sep="\n")


def test_pkg_executables_lists_every_node(ros2):
    out = ros2_cmd(ros2, "pkg", "executables").stdout.split("\n")
    listed = {tuple(line.split()) for line in out if line.startswith("ipb_")}
    declared = {(pkg, ep.name) for pkg in PACKAGES
                for ep in metadata.distribution(pkg).entry_points if ep.group == "console_scripts"}
    assert declared and declared <= listed


def test_a_user_session_with_the_ros2_command(ros2, ros_node, tmp_path):
    """ros2 run, param list/set (law swap, gain, refusals), service call (latch), topic hz."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import Image, JointState
    from std_msgs.msg import Bool, Float64, String

    from ipb_msgs import bag, qos

    seen = {"states": 0, "images": 0, "cal_status": 0, "est": 0}
    volts, diag_names = [], set()
    ros_node.create_subscription(JointState, "/ipb/joint_states",
                                 lambda m: seen.__setitem__("states", seen["states"] + 1), qos.SENSOR)
    ros_node.create_subscription(JointState, "/ipb/control/state_estimate",
                                 lambda m: seen.__setitem__("est", seen["est"] + 1), qos.SENSOR)
    ros_node.create_subscription(Image, "/ipb/camera/image_raw",
                                 lambda m: seen.__setitem__("images", seen["images"] + 1), qos.SENSOR)
    ros_node.create_subscription(String, "/calcheck/calibration/status",  # latched: not missed
                                 lambda m: seen.__setitem__("cal_status", seen["cal_status"] + 1), qos.LATCHED)
    ros_node.create_subscription(Float64, "/ipb/motor/voltage", lambda m: volts.append(m.data), qos.COMMAND)
    ros_node.create_subscription(DiagnosticArray, "/diagnostics",
                                 lambda m: diag_names.update(s.name.split(":")[0] for s in m.status), 50)
    right = ros_node.create_publisher(Bool, "/ipb/limit/right", qos.LATCHED)
    run = Running(ros2, tmp_path)
    bag_path = tmp_path / "run.mcap"
    try:
        run.start("ipb_sim", "plant", "-p", "rig:=upgraded", "-p", "initial_state:=[0.0, 3.19, 0.0, 0.0]")
        # profile.* given at start: used once the law is swapped to profile.  A square wave, not
        # a step: the cart must not reach the track's end (a trip, 0 V) however long a loaded
        # machine takes over the ros2 calls (a 0.2 V step got there once)
        run.start("ipb_control", "controller", "-p", "rig:=upgraded", "-p", "controller:=lqr",
                  "-p", "profile.kind:=square", "-p", "profile.amplitude:=0.2")
        run.start("ipb_bringup", "recorder", "-p", f"output:={bag_path}", "-p", "exclude:=[/ipb/camera/image_raw]")
        run.start("ipb_sim", "camera", "-p", "fps:=10.0")
        run.start("ipb_vision", "tracker")
        run.start("ipb_control", "calibration", "-r", "__ns:=/calcheck")
        run.start("ipb_daq", "bridge", "-r", "__ns:=/bridgecheck", "-p", f"port:={tmp_path / 'no_such_port'}")
        wanted = {"/ipb/plant", "/ipb/ipb_controller", "/ipb/tracker", "/calcheck/ipb_calibration",
                  "/bridgecheck/daq_bridge"}
        assert spin_until(ros_node, lambda: (wanted <= diag_names and seen["states"] > 200 and volts
                                             and seen["images"] and seen["cal_status"] and seen["est"]),
                          timeout=90.0), (seen, diag_names, len(volts))
        node = "/ipb/ipb_controller"
        # --no-daemon discovers anew each call: a node seen before its parameter services lists nothing
        listed = lambda: set(ros2_cmd(ros2, "param", "list", node, "--no-daemon").stdout.split())  # noqa: E731
        assert spin_until(ros_node, lambda: {"lqr.Q", "lqr.R", "lqr.K", "rate", "controller"} <= listed(),
                          timeout=90.0)
        described = ros2_cmd(ros2, "param", "describe", node, "lqr.Q", "--no-daemon")
        assert "state weights" in described.stdout, described.stdout + described.stderr
        res = ros2_cmd(ros2, "param", "set", node, "controller", "profile", "--no-daemon")
        assert "successful" in res.stdout, res.stdout + res.stderr
        assert spin_until(ros_node, lambda: (names := listed()) and "profile.amplitude" in names
                          and "lqr.Q" not in names, timeout=90.0)
        assert spin_until(ros_node, lambda: abs(volts[-1]) == 0.2, timeout=10.0), volts[-5:]  # a ±0.2 V square
        assert ros2_cmd(ros2, "param", "get", node, "profile.amplitude", "--no-daemon").stdout.split()[-1] == "0.2"
        res = ros2_cmd(ros2, "param", "set", node, "profile.amplitude", "0.1", "--no-daemon")
        assert "successful" in res.stdout, res.stdout + res.stderr
        assert spin_until(ros_node, lambda: abs(volts[-1]) == 0.1, timeout=10.0), volts[-5:]
        res = ros2_cmd(ros2, "param", "set", node, "profile.kind", "bogus", "--no-daemon")
        assert "kind must be one of" in res.stdout + res.stderr
        res = ros2_cmd(ros2, "param", "set", node, "rate", "10.0", "--no-daemon")
        assert "read-only" in (res.stdout + res.stderr).lower()
        right.publish(Bool(data=True))
        n = len(volts)
        assert spin_until(ros_node, lambda: len(volts) > n + 50 and volts[-1] == 0.0, timeout=10.0)
        right.publish(Bool(data=False))
        res = ros2_cmd(ros2, "service", "call", "/ipb/control/reset", "std_srvs/srv/Trigger")
        assert "cleared limit_right" in res.stdout, res.stdout + res.stderr
        assert spin_until(ros_node, lambda: abs(volts[-1]) == 0.1, timeout=10.0), volts[-5:]
        hz_log = tmp_path / "hz.log"
        with open(hz_log, "w") as out:
            hz = subprocess.Popen(["ros2", "topic", "hz", "/ipb/joint_states", "--window", "20"], env=ros2,
                                  stdout=out, stderr=subprocess.STDOUT, start_new_session=True)
            try:
                # it saw the plant's messages (no rate asserted: the machine is busy)
                assert spin_until(ros_node, lambda: "average rate" in hz_log.read_text(), timeout=60.0), \
                    hz_log.read_text()
            finally:
                os.killpg(hz.pid, signal.SIGINT)
                hz.wait(timeout=20)
    finally:
        run.stop()
    counts = bag.topics(bag_path)
    assert counts.get("/ipb/joint_states", 0) > 100 and "/ipb/control/law_demand" in counts


def test_emulator_runs_through_ros2_run(ros2):
    res = ros2_cmd(ros2, "run", "ipb_sim", "emulator", "--help")
    assert res.returncode == 0 and "usage" in res.stdout.lower(), res.stderr
