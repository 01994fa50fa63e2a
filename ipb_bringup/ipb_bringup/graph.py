"""Start and stop a node graph as separate processes (``ros2 launch`` for pip installs).

Every process gets the loopback DDS environment and the graph's
``ROS_DOMAIN_ID``; stopping sends SIGINT, then SIGTERM, then SIGKILL, each
after a grace period, so nodes finish their files (the recorder's bag).
"""
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field

from ipb_msgs.dds import loopback_env


@dataclass
class NodeSpec:
    """One node process: ``ipb run <package> <executable> --ros-args -p k:=v ... [-r __ns:=NS]``.

    ``namespace`` None keeps the node's own (``/ipb`` for every ipb node).
    """

    package: str
    executable: str
    parameters: dict = field(default_factory=dict)
    namespace: str = None

    def ros_arguments(self):
        """What follows ``--ros-args`` (also what the launch files pass as ``ros_arguments``)."""
        out = []
        for key, value in self.parameters.items():
            out += ["-p", f"{key}:={format_parameter(value)}"]
        if self.namespace is not None:
            out += ["-r", f"__ns:={self.namespace}"]
        return out

    def command(self):
        cmd = [sys.executable, "-m", "ipb_bringup.cli", "run", self.package, self.executable]
        args = self.ros_arguments()
        return cmd + (["--ros-args"] + args if args else [])


def format_parameter(value):
    """A Python value as a ``--ros-args -p`` literal (YAML)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(format_parameter(float(v) if isinstance(v, int) else v)
                              for v in value) + "]"
    return str(value)


class Graph:
    """A set of node processes sharing one environment.

    Parameters
    ----------
    nodes : list of NodeSpec
    domain_id : int, optional
        ``ROS_DOMAIN_ID`` for every process (inherited when None).
    log_dir : str, optional
        Each node's stdout/stderr goes to ``<log_dir>/<executable>.log``;
        inherited from this process when None.
    """

    def __init__(self, nodes, domain_id=None, log_dir=None):
        self.nodes = list(nodes)
        self.env = loopback_env(domain_id=domain_id)
        self.env["PYTHONUNBUFFERED"] = "1"
        self.log_dir = log_dir
        self.procs = []

    def start(self):
        for spec in self.nodes:
            out = None
            if self.log_dir:
                os.makedirs(self.log_dir, exist_ok=True)
                out = open(os.path.join(self.log_dir, f"{spec.executable}.log"), "w")
            proc = subprocess.Popen(spec.command(), env=self.env, stdout=out,
                                    stderr=subprocess.STDOUT if out else None,
                                    start_new_session=True)
            self.procs.append((spec, proc, out))
        return self

    @property
    def pids(self):
        return [p.pid for _, p, _ in self.procs]

    def failed(self):
        """Specs of processes that have already exited, with their return codes."""
        return [(spec, p.returncode) for spec, p, _ in self.procs if p.poll() is not None]

    def stop(self, grace=5.0, first=(), settle=0.5):
        """SIGINT, then SIGTERM, then SIGKILL; returns ``{executable: returncode}``.

        Processes whose executable is in ``first`` (the data sources) are
        stopped before the others, which get ``settle`` seconds to take what
        is still queued (so the recorder records the last samples).
        """
        early = [p for spec, p, _ in self.procs if spec.executable in first]
        if early:
            self._signal_all(early, grace)
            time.sleep(settle)
        self._signal_all([p for _, p, _ in self.procs], grace)
        codes = {}
        for spec, p, out in self.procs:
            p.wait(timeout=5)
            codes[spec.executable] = p.returncode
            if out:
                out.close()
        return codes

    @staticmethod
    def _signal_all(procs, grace):
        for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
            alive = [p for p in procs if p.poll() is None]
            if not alive:
                break
            for p in alive:
                try:
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    pass
            deadline = time.monotonic() + grace
            while time.monotonic() < deadline and any(p.poll() is None for p in alive):
                time.sleep(0.05)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
