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
* machine floor (printed first): missed periods of a loop in this process
  that only sleeps to the same grid, no ROS at all.

Usage: ``python benchmarks/control_latency.py [--duration 10] [--rates 500 1000]``.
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


def measure(rate, duration, domain_id, trigger="timer"):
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
                                                  "trigger": trigger})
    arrivals = []  # (perf_counter, seq)
    sent = {}      # seq -> publish perf_counter (latest use of that seq)
    with Graph([spec], domain_id=domain_id) as graph:
        import psutil

        controller = psutil.Process(graph.pids[0])
        rclpy.init()
        node = rclpy.create_node("ipb_latency_bench")
        # This side must cost less than the node it measures: raw bytes, a wait-set loop
        # (ipb_msgs.fast_loop), no executor; stopped before the node is destroyed.
        receiver = FastLoop(node, "latency-bench-receiver")
        receiver.subscribe(Float64, contract.MOTOR_VOLTAGE,
                           lambda data: arrivals.append((time.perf_counter(),
                                                         decode(decode_float64(data)))),
                           qos.COMMAND)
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
        cpu_percent = 100.0 * ((cpu1.user + cpu1.system) - (cpu0.user + cpu0.system)) \
            / (time.perf_counter() - wall0)
        time.sleep(0.2)
        receiver.stop()
        node.destroy_node()
        rclpy.try_shutdown()
    # match each sample k to the first arrival after its publish carrying its sequence number
    arr_t = np.array([a[0] for a in arrivals])
    arr_s = np.array([a[1] for a in arrivals])
    latencies, unanswered = [], 0
    for k in range(n):
        seq = k % SEQ_MODULUS
        window_end = publish_times[k] + 0.5  # the same seq comes back 10 s later at most
        i0 = np.searchsorted(arr_t, publish_times[k])
        i1 = np.searchsorted(arr_t, window_end)
        hit = np.flatnonzero(arr_s[i0:i1] == seq)
        if hit.size:
            latencies.append(arr_t[i0 + hit[0]] - publish_times[k])
        else:
            unanswered += 1
    gaps = np.diff(arr_t)
    missed = int(np.sum(np.maximum(0, np.round(gaps[gaps > 1.5 * period] / period) - 1)))
    lat = np.array(latencies) * 1e3
    return {"rate": rate, "trigger": trigger, "samples": n, "commands": len(arrivals),
            "p50_ms": float(np.percentile(lat, 50)), "p99_ms": float(np.percentile(lat, 99)),
            "max_ms": float(lat.max()), "unanswered": unanswered, "missed_cycles": missed,
            "longest_gap_ms": float(gaps.max() * 1e3) if gaps.size else math.nan,
            "longest_gap_at_s": float(arr_t[np.argmax(gaps)] - publish_times[0]) if gaps.size else math.nan,
            "gaps_over_10ms": int(np.sum(gaps > 0.010)),
            "controller_cpu_percent": cpu_percent,
            "late_publishes": int(np.sum(publish_times - due_times > period)),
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


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=10.0, help="seconds per rate (default 10)")
    parser.add_argument("--rates", type=float, nargs="+", default=[500.0, 1000.0])
    parser.add_argument("--triggers", nargs="+", default=["timer", "state"], choices=["timer", "state"],
                        help="controller node trigger modes to measure (default both)")
    parser.add_argument("--domain-id", type=int, default=100 + os.getpid() % 100)
    args = parser.parse_args(argv)
    try:
        import psutil
        load = os.getloadavg()
        print(f"machine: {psutil.cpu_count()} CPUs, load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    except (ImportError, OSError):
        pass
    for rate in args.rates:
        missed, longest, over10 = machine_floor(rate, min(args.duration, 10.0))
        print(f"machine floor: a do-nothing sleep loop at {rate:g} Hz for {min(args.duration, 10.0):g} s "
              f"missed {missed} periods, longest gap {longest:.1f} ms, {over10} gaps > 10 ms")
    print(f"{'trigger':>7} {'rate Hz':>8} {'samples':>8} {'p50 ms':>8} {'p99 ms':>8} {'max ms':>8} "
          f"{'unanswered':>10} {'missed':>7} {'longest gap ms':>15} {'node CPU %':>10} "
          f"{'late publishes':>14} {'max lateness ms':>15} {'gaps>10ms':>9} {'longest at s':>12}")
    for trigger in args.triggers:
        for rate in args.rates:
            r = measure(rate, args.duration, args.domain_id, trigger)
            print(f"{trigger:>7} {r['rate']:8g} {r['samples']:8d} {r['p50_ms']:8.3f} {r['p99_ms']:8.3f} "
                  f"{r['max_ms']:8.2f} "
                  f"{r['unanswered']:10d} {r['missed_cycles']:7d} {r['longest_gap_ms']:15.2f} "
                  f"{r['controller_cpu_percent']:10.1f} {r['late_publishes']:14d} "
                  f"{r['max_publish_lateness_ms']:15.2f} {r['gaps_over_10ms']:9d} "
                  f"{r['longest_gap_at_s']:12.2f}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
