"""Benchmark: does the lab panel, open and in use, slow the control loop?  Three phases, one run.

As ``benchmarks/viewer_loop_timing.py`` (each phase is ``benchmarks/control_latency.py``'s
measurement of the real controller node at ``--rate``: latency p50/p99/max, missed cycles, the
node's CPU; the floor is a do-nothing sleep loop), with phase B being the panel in use: the
viewer node with its lab on, Debian's headless chromium showing the page with the token (it
draws every animation frame and polls ``/lab/state`` twice a second), and a student's pace of
actions: every ``--every`` s an ``arm`` request (``armed:=true``, through the page's HTTP route,
the token check and the controller's SetParameters: the parameter callback runs under the
loop's lock, and the viewer then re-reads the parameter table).  A and A' run without a viewer.
The page and the actions run in a child process (the "student"), not in the measuring one.

    python benchmarks/viewer_lab_loop_timing.py [--duration 10] [--rate 500] [--every 0.5] [--no-browser]
        [--realtime-priority 10]

``--realtime-priority P`` runs the controller (and the benchmark's publisher and receiver, and
the floor) under ``SCHED_FIFO`` at P with ``trigger:=state``, the setting docs/control.md
recommends for a bench PC ("Real-time priority of the loop"); 0 (default) is normal scheduling.
The last line is the ratio of B's missed cycles to the mean of A and A' (the no-panel floor of
the same run) and to the machine floor.

``--every 0`` (the page open, no actions) and ``--no-browser`` (the actions without a page)
split phase B's cost between the two.
"""
import argparse
import collections
import json
import os
import subprocess
import sys
import threading
import time
import urllib.request
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))
import control_latency  # noqa: E402
from chromium_cdp import Browser, free_port  # noqa: E402
from viewer_loop_timing import floor_and_phase_a, measure, row  # noqa: E402

TOKEN = "benchmark-token-0123456789"


def drive(url, every, stop, answers):
    """POST an arm request every ``every`` s until ``stop``; appends ``(code, seconds)``."""
    body = json.dumps({"action": "arm", "armed": True, "client": "bench", "name": "bench"}).encode()
    while not stop.wait(every):
        req = urllib.request.Request(url + "lab/act", data=body, method="POST",
                                     headers={"Content-Type": "application/json", "X-IPB-Token": TOKEN})
        t0 = time.monotonic()
        try:
            with urllib.request.urlopen(req, timeout=10) as r:
                answers.append((r.status, time.monotonic() - t0))
        except OSError as exc:
            answers.append((getattr(exc, "code", 0), time.monotonic() - t0))


def panel_user(url, every, browser_wanted):
    """The student, in a process of its own: chromium showing the panel and an action every ``every`` s.

    Prints ``ready`` once the page is connected, then acts until SIGINT and prints its answers
    as JSON.  Not in the measuring process: there its threads would hold that process's GIL
    while the measurement's real-time publisher waits for it (the measure's own late samples).
    """
    import signal

    stop, answers, browser = threading.Event(), [], None
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    try:
        if browser_wanted:
            browser = Browser(url + f"?token={TOKEN}", free_port())
            browser.wait_for("ipb.connected && ipb.lab.reachable", 60)
        print("ready", flush=True)
        if every > 0:
            drive(url, every, stop, answers)
        else:
            stop.wait()
    finally:
        if browser is not None:
            browser.close()
    print(json.dumps(answers), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="seconds per phase (default 10)")
    ap.add_argument("--rate", type=float, default=500.0)
    ap.add_argument("--every", type=float, default=0.5, help="seconds between panel actions in B (0: none)")
    ap.add_argument("--no-browser", action="store_true", help="B without chromium (the actions alone)")
    ap.add_argument("--realtime-priority", type=int, default=0,
                    help="SCHED_FIFO priority of the controller and the floor (0: normal scheduling)")
    ap.add_argument("--domain-id", type=int, default=150 + os.getpid() % 50)
    ap.add_argument("--viewer-nice", type=int, default=0, help="the viewer node's nice parameter (default 0, as the node)")
    ap.add_argument("--panel-user", metavar="URL", help=argparse.SUPPRESS)  # the child process's role
    args = ap.parse_args()
    if args.panel_user:
        return panel_user(args.panel_user, args.every, not args.no_browser)
    from ipb_msgs.dds import loopback_env

    floor, a = floor_and_phase_a(args)
    env = dict(loopback_env(domain_id=args.domain_id), IPB_LAB_TOKEN=TOKEN)
    http_port = free_port()
    viewer = subprocess.Popen([sys.executable, "-m", "ipb_bringup.cli", "run", "ipb_bringup", "viewer", "--ros-args",
                               "-p", f"port:={free_port()}", "-p", f"http_port:={http_port}",
                               "-p", f"nice:={args.viewer_nice}", "-p", f"lab_dir:={Path(os.environ.get('TMPDIR', '/tmp')) / 'ipb_lab_bench'}"],
                              env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{http_port}/"
    user, browser_procs = None, []
    try:
        for _ in range(300):
            try:
                urllib.request.urlopen(url + "lab/state", timeout=2).read()
                break
            except OSError:
                time.sleep(0.2)
        import psutil

        user = subprocess.Popen([sys.executable, __file__, "--panel-user", url, "--every", str(args.every),
                                 *(["--no-browser"] if args.no_browser else [])], stdout=subprocess.PIPE, text=True)
        if user.stdout.readline().strip() != "ready":
            raise SystemExit("viewer_lab_loop_timing: error: the panel user did not get the page up")
        viewer_proc = psutil.Process(viewer.pid)
        browser_procs = psutil.Process(user.pid).children(recursive=True)
        cpu0 = [sum(p.cpu_times()[:2]) for p in [viewer_proc, *browser_procs]]
        t0 = time.monotonic()
        b = measure(args)
        elapsed = time.monotonic() - t0
        cpu = [100 * (sum(p.cpu_times()[:2]) - c) / elapsed for p, c in zip([viewer_proc, *browser_procs], cpu0)]
        user.send_signal(2)
        answers = json.loads(user.communicate(timeout=30)[0].strip().splitlines()[-1])
        what = "actions, no page" if args.no_browser else ("page open, in use" if args.every > 0 else "page open, idle")
        print(row(f"B  {what}", b), flush=True)
        ok = sorted(s for code, s in answers if code == 200)
        print(f"   viewer {cpu[0]:.1f} %, chromium {sum(cpu[1:]):.1f} % of a core during B; {len(ok)} of "
              f"{len(answers)} panel actions answered 200, median {1e3 * ok[len(ok) // 2] if ok else float('nan'):.0f} ms; "
              f"answers by code {dict(sorted(collections.Counter(code for code, _ in answers).items()))}")
    finally:
        if user is not None and user.poll() is None:
            user.kill()
            user.wait(timeout=10)
        for p in browser_procs:  # chromium, if the user process could not close it
            if p.is_running():
                p.kill()
        viewer.terminate()
        viewer.wait(timeout=20)
    a2 = measure(args)
    print(row("A' no viewer", a2), flush=True)
    for name, r in (("A", a), ("B", b), ("A'", a2)):
        print(f"   {name}: {r['late_publishes']} samples published late by this process, of the {r['on_time']} on "
              f"time the node answered {r['node_late']} late and {r['node_never']} never", flush=True)
    base = (a["missed_cycles"] + a2["missed_cycles"]) / 2
    print(f"missed cycles: B {b['missed_cycles']} against A/A' {a['missed_cycles']}/{a2['missed_cycles']} "
          f"(ratio B / mean(A, A') = {b['missed_cycles'] / base if base else float('inf'):.2f}); p99 B {b['p99_ms']:.3f} ms "
          f"against {a['p99_ms']:.3f}/{a2['p99_ms']:.3f} ms; machine floor {floor} missed", flush=True)


if __name__ == "__main__":
    main()
