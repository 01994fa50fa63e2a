"""Start and stop a node graph as separate processes (``ros2 launch`` for pip installs).

Every process gets the loopback DDS environment and the graph's
``ROS_DOMAIN_ID``; stopping sends SIGINT, then SIGTERM, then SIGKILL within
one time budget, so nodes finish their files (the recorder's bag), and no
node outlives the process that started it (:mod:`ipb_msgs.lifeline`).
"""
import os
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field

from ipb_msgs.dds import loopback_env
from ipb_msgs.lifeline import Lifeline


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
    """A set of node processes sharing one environment, tied to this process's life.

    Parameters
    ----------
    nodes : list of NodeSpec
    domain_id : int, optional
        ``ROS_DOMAIN_ID`` for every process (inherited when None).
    log_dir : str, optional
        Each node's stdout/stderr goes to ``<log_dir>/<executable>.log``;
        inherited from this process when None.

    Each node gets a :class:`ipb_msgs.lifeline.Lifeline`: it exits within
    :data:`ipb_msgs.lifeline.DEATH_BUDGET_S` of this process's death, by any
    cause.  Each is its own process group, so a terminal's Ctrl-C reaches
    only this process, which stops the graph in order (:meth:`stop`).
    """

    def __init__(self, nodes, domain_id=None, log_dir=None):
        self.nodes = list(nodes)
        self.env = loopback_env(domain_id=domain_id)
        self.env["PYTHONUNBUFFERED"] = "1"
        self.log_dir = log_dir
        self.procs = []
        self.killed = []  # executables that needed SIGKILL in stop()
        self.lifeline = None

    def start(self):
        self.lifeline = Lifeline()
        env = dict(self.env, **self.lifeline.env())
        for spec in self.nodes:
            out = None
            if self.log_dir:
                os.makedirs(self.log_dir, exist_ok=True)
                out = open(os.path.join(self.log_dir, f"{spec.executable}.log"), "w")
            proc = subprocess.Popen(spec.command(), env=env, stdout=out,
                                    stderr=subprocess.STDOUT if out else None,
                                    start_new_session=True, pass_fds=self.lifeline.fds)
            self.procs.append((spec, proc, out))
        self.lifeline.children_started([p.pid for _, p, _ in self.procs])
        return self

    @property
    def pids(self):
        return [p.pid for _, p, _ in self.procs]

    def failed(self):
        """Specs of processes that have already exited, with their return codes."""
        return [(spec, p.returncode) for spec, p, _ in self.procs if p.poll() is not None]

    def stop(self, budget=4.5, first=(), settle=0.5):
        """SIGINT, then SIGTERM, then SIGKILL, all within ``budget`` [s]; returns ``{executable: code}``.

        Processes whose executable is in ``first`` (the data sources) are
        stopped before the others, which get ``settle`` seconds to take what
        is still queued (so the recorder records the last samples).  SIGTERM
        goes out at 60 % of the budget, SIGKILL at 85 %; :attr:`killed` names
        the executables that needed it.
        """
        t0 = time.monotonic()
        if self.lifeline is not None:
            self.lifeline.stop_reaper()
        early = [p for spec, p, _ in self.procs if spec.executable in first]
        if early:
            self._signal(early, signal.SIGINT)
            self._wait(early, t0 + 0.3 * budget)
            time.sleep(max(0.0, min(settle, t0 + 0.4 * budget - time.monotonic())))
        everyone = [p for _, p, _ in self.procs]
        for sig, until in ((signal.SIGINT, 0.6), (signal.SIGTERM, 0.85), (signal.SIGKILL, 1.0)):
            alive = [p for p in everyone if p.poll() is None]
            if not alive:
                break
            if sig == signal.SIGKILL:
                self.killed = [spec.executable for spec, p, _ in self.procs if p in alive]
            self._signal(alive, sig)
            self._wait(alive, t0 + until * budget)
        codes = {}
        for spec, p, out in self.procs:
            p.wait(timeout=5)
            codes[spec.executable] = p.returncode
            if out:
                out.close()
        if self.lifeline is not None:
            self.lifeline.close()
        return codes

    @staticmethod
    def _signal(procs, sig):
        for p in procs:
            if p.poll() is None:
                try:
                    os.killpg(p.pid, sig)
                except ProcessLookupError:
                    pass

    @staticmethod
    def _wait(procs, until):
        while time.monotonic() < until and any(p.poll() is None for p in procs):
            time.sleep(0.02)

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()
