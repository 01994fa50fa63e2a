"""Kill ``ipb bringup``'s launcher every way it can die and count the node processes left.

Scenarios (issue 21): ``sigkill`` (SIGKILL to the launcher), ``sigterm``
(SIGTERM to the launcher alone), ``int-term`` (SIGINT to the launcher's
process group, SIGTERM 2 s later), ``rm-output``
(the output folder removed mid-run, then SIGINT).  Modes: ``sim``,
``sim-view`` (with the viewer on free ports) and ``hil`` (emulator + DAQ
bridge; the emulator's stats say whether it saw the motor braked).  Each
run waits for the graph to run (the first status line), records the
graph's processes, kills, then polls until they are gone or the deadline
(1 s after a SIGKILL, 6 s after a stop request) passes.

    python benchmarks/launcher_kills.py -n 20 --stress      # under stress-ng --cpu 2
    python benchmarks/launcher_kills.py -n 3 --modes sim hil --scenarios sigkill

Prints one line per run and a table of processes left and the slowest
exit per (mode, scenario).  ``tests/test_bringup_lifecycle_ros.py`` runs
each scenario once.
"""
import argparse
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

MODES = {"sim": ["sim"], "sim-view": ["sim", "--view"], "hil": ["hil"]}
SCENARIOS = ("sigkill", "sigterm", "int-term", "rm-output")
#: how long the graph may take to go: the issue's 1 s after the launcher's death, and
#: 5 s (the stop budget) + 1 s after a stop request
DEADLINE_S = {"sigkill": 1.0, "sigterm": 6.0, "int-term": 6.0, "rm-output": 6.0}
START_TIMEOUT_S = 120.0


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def bringup_argv(mode, record):
    argv = [sys.executable, "-m", "ipb_bringup.cli", "bringup", *MODES[mode], "--duration", "120",
            "--record", str(record), "--start-timeout", str(START_TIMEOUT_S)]
    if mode == "sim-view":
        argv += ["--param", f"viewer:port={free_port()}", "--param", f"viewer:http_port={free_port()}"]
    return argv


class Launcher:
    """A running ``ipb bringup`` in its own process group, its output collected."""

    def __init__(self, mode, folder, env=None):
        self.mode, self.folder = mode, Path(folder)
        self.record = self.folder / "out" / "run.mcap"
        self.proc = subprocess.Popen(bringup_argv(mode, self.record), stdout=subprocess.PIPE,
                                     stderr=subprocess.PIPE, text=True, env=env, start_new_session=True)
        self.out, self.err = [], []
        self.running = threading.Event()
        self._readers = [threading.Thread(target=self._read, args=(self.proc.stdout, self.out, True), daemon=True),
                         threading.Thread(target=self._read, args=(self.proc.stderr, self.err, False), daemon=True)]
        for r in self._readers:
            r.start()

    def _read(self, stream, lines, watch):
        for line in stream:
            lines.append(line)
            if watch and line.startswith("  t="):  # the status line: samples and commands flow
                self.running.set()

    def wait_running(self, timeout=START_TIMEOUT_S):
        end = time.monotonic() + timeout
        while time.monotonic() < end and self.proc.poll() is None and not self.running.is_set():
            self.running.wait(0.1)
        return self.running.is_set()

    def graph(self):
        """``[psutil.Process]`` of every process the launcher started (recursively)."""
        import psutil

        return psutil.Process(self.proc.pid).children(recursive=True)

    def finish(self, timeout=30.0):
        try:
            self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(5)
        for r in self._readers:
            r.join(5)
        return self.proc.returncode


def alive(procs):
    """The ones still running (a zombie waiting for its new parent counts as gone)."""
    import psutil

    left = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                left.append(p)
        except psutil.NoSuchProcess:
            pass
    return left


def wait_gone(procs, deadline_s, gone_at=None):
    """Poll until every process of ``procs`` is gone or ``deadline_s`` passed: ``(left, seconds)``.

    ``gone_at``, a dict, receives ``{pid: seconds}`` of each exit seen.
    """
    start = time.monotonic()
    left = alive(procs)
    while left and time.monotonic() - start < deadline_s:
        time.sleep(0.01)
        still = alive(left)
        if gone_at is not None:
            gone_at.update({p.pid: time.monotonic() - start for p in left if p not in still})
        left = still
    return left, time.monotonic() - start


def _name(p):
    try:
        cmd = p.cmdline()
        if "ipb_msgs.lifeline" in cmd:
            return "reaper"
        return cmd[cmd.index("run") + 2] if "run" in cmd else " ".join(cmd[:3])
    except Exception:  # noqa: BLE001 - gone meanwhile
        return str(p.pid)


def run_once(mode, scenario, folder, env=None):
    """One launch and kill; returns a dict of what happened (``left`` = names of processes left)."""
    launcher = Launcher(mode, folder, env)
    try:
        return _kill_and_watch(launcher, mode, scenario)
    finally:  # interrupted: nothing of this run may stay behind
        if launcher.proc.poll() is None:
            os.killpg(launcher.proc.pid, signal.SIGKILL)
            launcher.proc.wait(10)


def _kill_and_watch(launcher, mode, scenario):
    result = {"mode": mode, "scenario": scenario, "started": launcher.wait_running()}
    procs = launcher.graph()
    names = {p.pid: _name(p) for p in procs}
    result["nodes"] = sorted(n for n in names.values() if n != "reaper")
    if scenario in ("sigkill", "sigterm"):
        os.kill(launcher.proc.pid, signal.SIGKILL if scenario == "sigkill" else signal.SIGTERM)
        t0 = time.monotonic()
    elif scenario == "int-term":
        os.killpg(launcher.proc.pid, signal.SIGINT)
        t0 = time.monotonic()
        while launcher.proc.poll() is None and time.monotonic() - t0 < 2.0:
            time.sleep(0.01)
        if launcher.proc.poll() is None:
            os.killpg(launcher.proc.pid, signal.SIGTERM)
    else:
        shutil.rmtree(launcher.record.parent)
        time.sleep(0.5)  # the graph runs on without its folder for a moment
        os.kill(launcher.proc.pid, signal.SIGINT)
        t0 = time.monotonic()
    gone_at, waited = {}, time.monotonic() - t0
    left, _ = wait_gone(procs, DEADLINE_S[scenario] - waited, gone_at)
    result["seconds"] = time.monotonic() - t0
    # the nodes alone (the reaper waits REAP_AFTER_S before it looks, then goes too)
    result["nodes_seconds"] = waited + max((t for pid, t in gone_at.items() if names[pid] != "reaper"), default=0.0)
    result["left"] = sorted(names[p.pid] for p in left)
    for p in left:  # never leave them running, whatever the result
        try:
            p.kill()
        except Exception:  # noqa: BLE001
            pass
    result["launcher_exit"] = launcher.finish()
    result["traceback"] = "Traceback" in "".join(launcher.err)
    result["stderr"] = "".join(launcher.err)[-2000:]
    if mode == "hil":
        from ipb_bringup.delivery import stats_path

        stats = Path(stats_path(str(launcher.record.parent / "run_logs"), "emulator"))
        try:
            facts = json.loads(stats.read_text())
            # the bridge's own BRAKE came last; braked at all (that, or the firmware's watchdog)
            result["braked"] = facts.get("brake_commands", 0) > 0 and facts.get("last_command") == "BRAKE"
            result["motor_braked"] = bool(facts.get("braked_at_exit"))
        except (OSError, ValueError):
            result["braked"] = result["motor_braked"] = None if scenario == "rm-output" else False
    return result


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=20, help="repetitions of each (mode, scenario) (default 20)")
    ap.add_argument("--modes", nargs="+", default=list(MODES), choices=list(MODES))
    ap.add_argument("--scenarios", nargs="+", default=list(SCENARIOS), choices=SCENARIOS)
    ap.add_argument("--stress", action="store_true", help="run stress-ng --cpu 2 beside it")
    args = ap.parse_args(argv)
    from ipb_msgs.dds import loopback_env

    env = dict(loopback_env(domain_id=101 + os.getpid() % 115), PYTHONUNBUFFERED="1")
    signal.signal(signal.SIGTERM, signal.default_int_handler)  # a stop of the benchmark cleans up
    signal.signal(signal.SIGINT, signal.default_int_handler)  # (also when started with SIGINT ignored)
    stress = subprocess.Popen(["stress-ng", "--cpu", "2", "--quiet"], start_new_session=True) if args.stress else None
    rows = []
    try:
        for mode in args.modes:
            for scenario in args.scenarios:
                for i in range(args.n):
                    with tempfile.TemporaryDirectory(prefix="ipb_kills_") as folder:
                        r = run_once(mode, scenario, folder, env)
                    rows.append(r)
                    print(f"{mode:8s} {scenario:9s} #{i + 1:2d}: started {r['started']}, left {r['left'] or 0}, "
                          f"nodes gone in {r['nodes_seconds']:.3f} s, all in {r['seconds']:.3f} s, "
                          f"launcher exit {r['launcher_exit']}"
                          + (f", BRAKE last {r['braked']}, motor braked {r['motor_braked']}" if "braked" in r else "")
                          + (", TRACEBACK" if r["traceback"] else ""), flush=True)
    finally:
        if stress is not None:
            os.killpg(stress.pid, signal.SIGTERM)
            stress.wait(10)
    print("\n| mode | scenario | runs | started | processes left | slowest node exit [s] | slowest exit incl. "
          "reaper [s] | bridge's BRAKE last | motor braked at exit | tracebacks |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    bad = 0
    for mode in args.modes:
        for scenario in args.scenarios:
            rs = [r for r in rows if r["mode"] == mode and r["scenario"] == scenario]
            left = sum(len(r["left"]) for r in rs)
            braked = [r.get("braked") for r in rs if r.get("braked") is not None]
            motor = [r.get("motor_braked") for r in rs if r.get("motor_braked") is not None]
            tb = sum(r["traceback"] for r in rs)
            bad += left + tb + sum(not r["started"] for r in rs) + sum(not b for b in motor)
            print(f"| {mode} | {scenario} | {len(rs)} | {sum(r['started'] for r in rs)} | {left} | "
                  f"{max(r['nodes_seconds'] for r in rs):.3f} | {max(r['seconds'] for r in rs):.3f} | "
                  f"{f'{sum(braked)}/{len(braked)}' if braked else '-'} | "
                  f"{f'{sum(motor)}/{len(motor)}' if motor else '-'} | {tb} |")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
