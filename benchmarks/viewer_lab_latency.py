"""Benchmark: from a click on the lab panel to the parameter changed on the controller node.

A real graph (plant, controller, viewer in lockstep: ``tests/lab_graph.py``), Debian's headless
chromium showing the panel with the token, and this process's own rclpy node listening to
``/parameter_events``.  Each of ``--clicks`` clicks types a new value into the ``lqr.x_ref`` field
and clicks its *set* button through the DevTools protocol; the latency is from just before the
click is sent to chromium to the arrival here of the controller's parameter event carrying the
new value (an upper bound: it includes the DevTools round trip and this process's wake-up).
Also printed: the page's own round trip of the request (fetch sent to answer received), and,
interleaved with the clicks as the machine's own reference, the same change made directly from
this process with rclpy's parameter client (what ``ros2 param set`` does), timed the same way.

    python benchmarks/viewer_lab_latency.py [--clicks 40]
"""
import argparse
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clicks", type=int, default=40)
    ap.add_argument("--domain-id", type=int, default=150 + os.getpid() % 50)
    args = ap.parse_args()
    from ipb_msgs.dds import apply_loopback_env

    apply_loopback_env(args.domain_id)
    import rclpy
    from rcl_interfaces.msg import ParameterEvent

    from chromium_cdp import Browser, free_port
    from lab_graph import TOKEN, LabGraph

    rclpy.init()
    node = rclpy.create_node("lab_latency_probe")
    seen = {}  # value -> monotonic arrival
    node.create_subscription(ParameterEvent, "/parameter_events", lambda m: [
        seen.setdefault(round(p.value.double_value, 6), time.monotonic())
        for p in m.changed_parameters if m.node == "/ipb/ipb_controller" and p.name == "lqr.x_ref"], 100)
    stop = threading.Event()
    spinner = threading.Thread(target=lambda: [rclpy.spin_once(node, timeout_sec=0.05) for _ in iter(stop.is_set, True)],
                               daemon=True)
    spinner.start()
    graph = LabGraph(dict(os.environ, PYTHONUNBUFFERED="1"), Path(tempfile.mkdtemp(prefix="ipb_lab_latency_")))
    browser = None
    latencies, page_ms, direct, failures = [], [], [], []
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(node, "/ipb/ipb_controller")
    try:
        graph.wait(lambda s: s["reachable"] and s["law"] == "lqr", 120)
        browser = Browser(graph.url + f"?token={TOKEN}", free_port())
        if not browser.wait_for("ipb.connected && ipb.lab.reachable && !!document.getElementById('in_lqr_x_ref')", 60):
            raise RuntimeError("the panel did not come up")
        print(f"load average {os.getloadavg()[0]:.2f}; {args.clicks} clicks on lqr.x_ref's set button")
        for k in range(args.clicks):
            value = round(0.001 * (k + 1), 6)
            browser.evaluate(f"document.getElementById('in_lqr_x_ref').value = '{value}';"
                             "document.getElementById('in_lqr_x_ref').dataset.dirty = '1'")
            browser.wait_for("!document.getElementById('set_lqr_x_ref').disabled", 30)
            t0 = time.monotonic()
            browser.evaluate("document.getElementById('set_lqr_x_ref').click()")
            end = t0 + 20.0
            while value not in seen and time.monotonic() < end:
                time.sleep(0.001)
            if value in seen:
                latencies.append(1e3 * (seen[value] - t0))
            if browser.wait_for("ipb.lab.answer && ipb.lab.answer.action === 'param'", 20):
                answer = browser.evaluate("ipb.lab.answer")
                page_ms.append(answer["ms"])
                if not answer["ok"] or value not in seen:
                    failures.append(f"click {k}: {answer['code']} {answer['text']}")
            else:
                failures.append(f"click {k}: no answer on the page")
            browser.evaluate("ipb.lab.answer = null")
            time.sleep(0.3)  # a student's pace, not a flood (the budget would refuse that)
            value = -value
            msg = Parameter(name="lqr.x_ref", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                                   double_value=value))
            t0 = time.monotonic()
            client.set_parameters([msg])
            while value not in seen and time.monotonic() < t0 + 10.0:
                time.sleep(0.001)
            if value in seen:
                direct.append(1e3 * (seen[value] - t0))
            time.sleep(0.3)
        lat, page = np.array(latencies), np.array(page_ms)
        print(f"{len(failures)} of {args.clicks} clicks not seen on the node: {failures}")
        print(f"click -> parameter event on the node: median {np.median(lat):.1f} ms, p90 "
              f"{np.percentile(lat, 90):.1f} ms, max {lat.max():.1f} ms (n = {lat.size})")
        ref = np.array(direct)
        print(f"direct SetParameters (ros2 param set's path): median {np.median(ref):.1f} ms, p90 "
              f"{np.percentile(ref, 90):.1f} ms, max {ref.max():.1f} ms (n = {ref.size}); ratio of medians "
              f"{np.median(lat) / np.median(ref):.2f}")
        print(f"page's request round trip:          median {np.median(page):.1f} ms, p90 "
              f"{np.percentile(page, 90):.1f} ms, max {page.max():.1f} ms")
    finally:
        if browser is not None:
            browser.close()
        graph.close()
        stop.set()
        spinner.join(timeout=5)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
