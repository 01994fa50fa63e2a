"""JointState -> voltage latency of the controller node across processes over DDS.

This process publishes ``/ipb/joint_states`` at the control rate; the
controller node (a separate process, ``ipb run ipb_control controller``)
runs the :class:`Echo` law, whose voltage encodes the sequence number the
JointState carried, so each command can be matched to the sample it was
computed from.  Reported per rate:

* latency p50 / p99 / max [ms]: JointState publish -> first voltage
  computed from it arriving back here.  With ``trigger:=timer`` (the node's
  default) this includes waiting for the node's next timer tick, up to one
  period; with ``trigger:=state`` the node answers each arrival;
* unanswered samples: JointStates no voltage was ever computed from;
* missed cycles: controller periods with no voltage arriving (from the gaps
  between arrivals longer than 1.5 periods);
* node CPU %: the controller process's CPU time over the run (100 % = one core);
* late publishes: samples this process itself published more than one period
  after their due time (its own stalls; they also show up as missed cycles);
* node wake-ups per sample by thread: voluntary context switches of each of the
  node's threads over the run per sample (what a cycle costs beyond its instructions);
* machine floor (printed first): missed periods of a loop in this process
  that only sleeps to the same grid, no ROS at all.

Who missed what (the totals above charge this process's own lateness to the
node): of the samples published *on time* (within one period of their due
time), the **node's misses** are those answered more than one period
(``trigger:=state``; two with the timer, whose tick is up to a period away)
after their publish, or never (with the timer that includes samples a newer
one superseded before the tick); ``node share`` is that fraction of the on-time
samples, and ``ratio`` divides it by the floor's fraction of missed periods
(measured just before, in this process, at the same priority).  The arrival
stamps come from this process's receiving thread, so a stall of that thread
still counts against the node: the ratio is an upper bound.

``--realtime-priorities 0 10`` repeats everything (floor included) with this
process (its publishing thread, its receiving thread and the DDS threads it
starts) under ``SCHED_FIFO`` at each priority and the node given
``-p realtime_priority:=`` the same; 0 is normal scheduling.

Usage: ``python benchmarks/control_latency.py [--duration 10] [--rates 500 1000]
[--triggers state] [--realtime-priorities 0 10]``.
"""
import argparse
import math
import os
import sys
import time

import numpy as np

SEQ_MODULUS = 5000
X_PER_SEQ = 2e-6     # m of "cart position" per sequence number (|x| < 1 cm)
VOLTS_PER_X = 1000.0  # the echo law's gain: volts = 1000 * x (< 10 V)


try:
    from ipb_control.plugin import Controller
except ImportError:  # only the benchmark's parent needs ipb_control importable here
    Controller = object


class Echo(Controller):
    """Voltage = 1000 x: echoes the sequence number encoded in the cart position."""

    name = "echo"

    def update(self, t, state):
        return VOLTS_PER_X * state[0]


def decode(volts):
    return int(round(volts / VOLTS_PER_X / X_PER_SEQ)) % SEQ_MODULUS


def set_priority(priority):
    """This thread under ``SCHED_FIFO`` at ``priority``, or back to normal with 0."""
    from ipb_msgs.realtime import make_realtime

    if priority == 0:
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
        return
    why = make_realtime(priority)
    if why is not None:
        raise SystemExit(f"control_latency: error: {why}")


def thread_cpu(pid):
    """{thread name: CPU seconds} of process ``pid``'s threads (Linux ``/proc``)."""
    import psutil

    out = {}
    for t in psutil.Process(pid).threads():
        try:
            with open(f"/proc/{pid}/task/{t.id}/comm") as f:
                name = f.read().strip()
        except OSError:
            continue
        out[name] = out.get(name, 0.0) + t.user_time + t.system_time
    return out


def thread_wakeups(pid):
    """{thread name: voluntary context switches so far} of process ``pid``'s threads (Linux ``/proc``).

    A thread that blocks in a wait and is woken counts one each time: the
    difference over a run, divided by the samples, is that thread's wake-ups
    per sample.
    """
    out = {}
    try:
        tids = os.listdir(f"/proc/{pid}/task")
    except OSError:
        return out
    for tid in tids:
        try:
            with open(f"/proc/{pid}/task/{tid}/comm") as f:
                name = f.read().strip()
            with open(f"/proc/{pid}/task/{tid}/status") as f:
                switches = next(int(line.split()[1]) for line in f if line.startswith("voluntary_ctxt_switches"))
        except (OSError, StopIteration, ValueError):
            continue
        out[name] = out.get(name, 0) + switches
    return out


def per_thread_wakeups(before, after, samples):
    """Wake-ups per sample by thread name (names with more than 0.05 per sample)."""
    use = {n: (after[n] - before.get(n, 0)) / samples for n in after}
    return {n: round(u, 2) for n, u in sorted(use.items(), key=lambda kv: -kv[1]) if u > 0.05}


def per_thread_percent(before, after, elapsed):
    """CPU % of a core per thread name over ``elapsed`` s, largest first (names with > 0.5 %)."""
    use = {n: 100.0 * (after[n] - before.get(n, 0.0)) / elapsed for n in after}
    return {n: round(u, 1) for n, u in sorted(use.items(), key=lambda kv: -kv[1]) if u > 0.5}


def attribute(due, published, latency, period, deadline):
    """Split the samples' misses between this process (late publish) and the node.

    Parameters
    ----------
    due, published : ndarray
        Each sample's due and actual publish time [s].
    latency : ndarray
        Publish -> answer [s], NaN when never answered.
    period : float
        Control period [s].
    deadline : float
        Publish -> answer beyond which an on-time sample counts as the node's miss [s]:
        one period with ``trigger:=state``, two with the timer (which waits up to a
        period for its tick by design).

    Returns
    -------
    dict
        ``late_publishes`` (published more than a period late), ``on_time``,
        ``node_late`` / ``node_never`` (on-time samples answered after the
        deadline / never), ``node_share`` (their fraction of
        the on-time samples) and the on-time samples' latency p50/p99 [ms].
    """
    late_pub = published - due > period
    on_time = ~late_pub
    lat = latency[on_time]
    never = np.isnan(lat)
    late = ~never & (np.nan_to_num(lat, nan=0.0) > deadline)
    answered = lat[~never] * 1e3
    n_on = int(on_time.sum())
    return {"late_publishes": int(late_pub.sum()), "on_time": n_on, "node_late": int(late.sum()),
            "node_never": int(never.sum()),
            "node_share": float((late.sum() + never.sum()) / n_on) if n_on else math.nan,
            "on_time_p50_ms": float(np.percentile(answered, 50)) if answered.size else math.nan,
            "on_time_p99_ms": float(np.percentile(answered, 99)) if answered.size else math.nan}


def measure(rate, duration, domain_id, trigger="timer", priority=0):
    import rclpy
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from ipb_bringup.graph import Graph, NodeSpec
    from ipb_msgs import contract, qos
    from ipb_msgs.cdr import JointStateEncoder, decode_float64
    from ipb_msgs.dds import apply_loopback_env
    from ipb_msgs.fast_loop import FastLoop

    apply_loopback_env(domain_id)
    here = os.path.dirname(os.path.abspath(__file__))
    os.environ["PYTHONPATH"] = here + os.pathsep + os.environ.get("PYTHONPATH", "")
    spec = NodeSpec("ipb_control", "controller", {"rig": "upgraded", "rate": float(rate),
                                                  "controller": "control_latency:Echo",
                                                  "trigger": trigger,
                                                  # the echo must see the published x itself: the
                                                  # Kalman filter (the default since issue 22) smooths it
                                                  "estimator": "filtered_difference",
                                                  "realtime_priority": int(priority)})
    arrivals = []  # (perf_counter, seq)
    sent = {}      # seq -> publish perf_counter (latest use of that seq)
    with Graph([spec], domain_id=domain_id) as graph:
        import psutil

        controller = psutil.Process(graph.pids[0])
        # after the node's process started (it would inherit the policy); before rclpy.init,
        # so the DDS threads this process starts inherit it
        set_priority(priority)
        rclpy.init()
        node = rclpy.create_node("ipb_latency_bench")
        # This side must cost less than the node it measures: raw bytes taken in the DDS thread
        # that received them (a direct subscription of ipb_msgs.fast_loop: no second wake-up,
        # so the arrival stamp is the receive thread's), no executor; stopped before the node is
        # destroyed.  Every DDS entity of this process exists before receiver.start().
        receiver = FastLoop(node, "latency-bench-receiver", realtime_priority=int(priority))
        receiver.subscribe(Float64, contract.MOTOR_VOLTAGE,
                           lambda data: arrivals.append((time.perf_counter(),
                                                         decode(decode_float64(data)))),
                           qos.COMMAND, direct=True)
        pub = node.create_publisher(JointState, contract.JOINT_STATES, qos.SENSOR)
        encoder = JointStateEncoder()
        import gc
        gc.collect()
        gc.freeze()  # the same as the nodes do (ipb_msgs.node_main): no full-collection stalls
        # The publishing loop and the receiving executor thread share the GIL; with the default
        # 5 ms switch interval a waking publisher can wait that long for it (a late publish).
        sys.setswitchinterval(1e-4)
        receiver.start()
        deadline = time.monotonic() + 30.0
        while not arrivals and time.monotonic() < deadline:  # wait for the node to come up
            pub.publish(encoder.encode(0.0, (0.0, math.pi), (0.0, 0.0)))
            time.sleep(0.05)
        if not arrivals:
            raise RuntimeError("the controller node never answered")
        time.sleep(0.5)
        arrivals.clear()
        cpu0 = controller.cpu_times()
        threads0 = thread_cpu(controller.pid)
        wakes0 = thread_wakeups(controller.pid)
        wall0 = time.perf_counter()
        period = 1.0 / rate
        n = int(duration * rate)
        publish_times = np.empty(n)
        due_times = np.empty(n)
        t0 = time.perf_counter() + 0.1
        for k in range(n):
            target = t0 + k * period
            left = target - time.perf_counter()
            if left > 0:  # plain sleep: a busy wait would hold the GIL from the receiving thread
                time.sleep(left)
            seq = k % SEQ_MODULUS
            msg = encoder.encode(k * period, (seq * X_PER_SEQ, math.pi), (0.0, 0.0))
            now = time.perf_counter()
            pub.publish(msg)
            publish_times[k] = now
            due_times[k] = target
        cpu1 = controller.cpu_times()
        threads1 = thread_cpu(controller.pid)
        wakes1 = thread_wakeups(controller.pid)
        elapsed = time.perf_counter() - wall0
        cpu_percent = 100.0 * ((cpu1.user + cpu1.system) - (cpu0.user + cpu0.system)) / elapsed
        time.sleep(0.2)
        receiver.stop()
        node.destroy_node()
        rclpy.try_shutdown()
        set_priority(0)
    # match each sample k to the first arrival after its publish carrying its sequence number
    arr_t = np.array([a[0] for a in arrivals])
    arr_s = np.array([a[1] for a in arrivals])
    latency = np.full(n, np.nan)
    for k in range(n):
        seq = k % SEQ_MODULUS
        window_end = publish_times[k] + 0.5  # the same seq comes back 10 s later at most
        i0 = np.searchsorted(arr_t, publish_times[k])
        i1 = np.searchsorted(arr_t, window_end)
        hit = np.flatnonzero(arr_s[i0:i1] == seq)
        if hit.size:
            latency[k] = arr_t[i0 + hit[0]] - publish_times[k]
    unanswered = int(np.isnan(latency).sum())
    gaps = np.diff(arr_t)
    missed = int(np.sum(np.maximum(0, np.round(gaps[gaps > 1.5 * period] / period) - 1)))
    lat = latency[~np.isnan(latency)] * 1e3
    return {**attribute(due_times, publish_times, latency, period, period * (2 if trigger == "timer" else 1)),
            "rate": rate, "trigger": trigger, "priority": priority, "samples": n, "commands": len(arrivals),
            "p50_ms": float(np.percentile(lat, 50)), "p99_ms": float(np.percentile(lat, 99)),
            "max_ms": float(lat.max()), "unanswered": unanswered, "missed_cycles": missed,
            "longest_gap_ms": float(gaps.max() * 1e3) if gaps.size else math.nan,
            "longest_gap_at_s": float(arr_t[np.argmax(gaps)] - publish_times[0]) if gaps.size else math.nan,
            "gaps_over_10ms": int(np.sum(gaps > 0.010)),
            "controller_cpu_percent": cpu_percent,
            "thread_cpu_percent": per_thread_percent(threads0, threads1, elapsed),
            "thread_wakeups_per_sample": per_thread_wakeups(wakes0, wakes1, n),
            "max_publish_lateness_ms": float(np.max(publish_times - due_times) * 1e3)}


def machine_floor(rate, duration):
    """Missed periods of a loop that does nothing but sleep to a ``rate`` Hz grid (no ROS).

    What the machine itself allows: any gap longer than 1.5 periods here is
    the scheduler's (or the VM host's), not DDS's or rclpy's.
    """
    period = 1.0 / rate
    n = int(duration * rate)
    wake = np.empty(n)
    t0 = time.perf_counter()
    for k in range(n):
        left = t0 + (k + 1) * period - time.perf_counter()
        if left > 0:
            time.sleep(left)
        wake[k] = time.perf_counter()
    gaps = np.diff(wake)
    missed = int(np.sum(np.maximum(0, np.round(gaps[gaps > 1.5 * period] / period) - 1)))
    return missed, float(gaps.max() * 1e3), int(np.sum(gaps > 0.010))


def start_stress(cpus, seconds):
    """``stress-ng --cpu cpus`` beside the run (normal priority), ended by itself after ``seconds``."""
    import shutil
    import subprocess

    if shutil.which("stress-ng") is None:
        raise SystemExit("control_latency: error: --stress-cpu needs stress-ng (apt-get install stress-ng)")
    return subprocess.Popen(["stress-ng", "--cpu", str(cpus), "--timeout", f"{int(seconds) + 1}s"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="seconds per rate (default 10)")
    parser.add_argument("--rates", type=float, nargs="+", default=[500.0, 1000.0])
    parser.add_argument("--triggers", nargs="+", default=["timer", "state"], choices=["timer", "state"],
                        help="controller node trigger modes to measure (default both)")
    parser.add_argument("--realtime-priorities", type=int, nargs="+", default=[0],
                        help="SCHED_FIFO priorities to measure at, 0 = normal (default 0)")
    parser.add_argument("--stress-cpu", type=int, default=0,
                        help="run stress-ng --cpu N beside the whole run (default 0: none)")
    parser.add_argument("--domain-id", type=int, default=100 + os.getpid() % 100)
    args = parser.parse_args(argv)
    floor_s = args.duration  # as many periods as each measured run
    stress = None
    if args.stress_cpu:
        runs = len(args.realtime_priorities) * len(args.rates) * (len(args.triggers) * (args.duration + 8) + floor_s)
        stress = start_stress(args.stress_cpu, runs + 60)
        time.sleep(1.0)
    try:
        import psutil
        load = os.getloadavg()
        print(f"machine: {psutil.cpu_count()} CPUs, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}"
              f"{f'; stress-ng --cpu {args.stress_cpu} beside' if stress else ''}")
    except (ImportError, OSError):
        pass
    print(f"{'prio':>4} {'trigger':>7} {'rate Hz':>7} {'samples':>7} {'p50 ms':>7} {'p99 ms':>7} {'max ms':>7} "
          f"{'never':>6} {'missed':>6} {'late pub':>8} {'on time':>7} {'node late':>9} {'node never':>10} "
          f"{'node %':>7} {'floor %':>7} {'ratio':>6} {'on-time p99':>11} {'gap ms':>7} {'CPU %':>6}")
    try:
        for priority in args.realtime_priorities:
            floors = {}
            for rate in args.rates:
                set_priority(priority)
                try:
                    missed, longest, over10 = machine_floor(rate, floor_s)
                finally:
                    set_priority(0)
                floors[rate] = missed / (floor_s * rate)
                print(f"floor at priority {priority}: a do-nothing sleep loop at {rate:g} Hz for {floor_s:g} s "
                      f"missed {missed} periods ({100 * floors[rate]:.2f} %), longest gap {longest:.1f} ms, "
                      f"{over10} gaps > 10 ms", flush=True)
            for trigger in args.triggers:
                for rate in args.rates:
                    r = measure(rate, args.duration, args.domain_id, trigger, priority)
                    ratio = r["node_share"] / floors[rate] if floors[rate] else math.inf
                    print(f"{priority:4d} {trigger:>7} {r['rate']:7g} {r['samples']:7d} {r['p50_ms']:7.3f} "
                          f"{r['p99_ms']:7.3f} {r['max_ms']:7.1f} {r['unanswered']:6d} {r['missed_cycles']:6d} "
                          f"{r['late_publishes']:8d} {r['on_time']:7d} {r['node_late']:9d} {r['node_never']:10d} "
                          f"{100 * r['node_share']:7.2f} {100 * floors[rate]:7.2f} {ratio:6.2f} "
                          f"{r['on_time_p99_ms']:11.3f} {r['longest_gap_ms']:7.1f} "
                          f"{r['controller_cpu_percent']:6.1f}", flush=True)
                    print(f"     node CPU by thread [% of a core]: {r['thread_cpu_percent']}", flush=True)
                    print(f"     node wake-ups per sample by thread: {r['thread_wakeups_per_sample']}", flush=True)
    finally:
        if stress is not None:
            stress.terminate()
            stress.wait(10)
    if stress is not None:
        load = os.getloadavg()
        print(f"load average at the end: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
