"""Screenshot of the viewer page during a simulated balance.

``--live`` (the README's picture): runs ``ipb bringup sim --view --lockstep`` (the default LQR
balance on the upgraded rig after a 5 deg disturbance, on sim time so a loaded machine cannot
tip it over) and photographs the page in Debian's headless chromium 5 s into the run.

Without it: simulates the default LQR balance on the upgraded rig released 5 deg off upright
(ipb_control.closed_loop, in process), writes it as a contract bag, plays it into the
viewer (``ipb view``'s player) and photographs the page in Debian's headless chromium at 2.5 s.

    python scripts/viewer_screenshot.py [--out-png docs/img/viewer_page.png]
"""
import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
from chromium_cdp import Browser, free_port  # noqa: E402

from ipb_bringup.cli_view import BagPlayer, load_messages  # noqa: E402
from ipb_bringup.viewer import feed as feedmod, scene  # noqa: E402
from ipb_bringup.viewer.server import ViewerServer  # noqa: E402
from ipb_control.closed_loop import run_closed_loop  # noqa: E402
from ipb_msgs import bag, contract  # noqa: E402
from ipb_msgs.rig import load_rig  # noqa: E402

AT = 2.5


def write_balance(path, rig):
    run = run_closed_loop(rig, "lqr", theta0_deg=5.0, duration=4.0, stop_on_trip=False)
    with bag.BagWriter(path) as w:
        for t, m, s, u in zip(run.t, run.measured, run.state, run.u):
            w.write_joint_state(contract.JOINT_STATES, t, m)
            w.write_joint_state(contract.SIM_TRUE_JOINT_STATES, t, s[:2], s[2:4])
            w.write_float64(contract.MOTOR_VOLTAGE, t, u)
        w.write(feedmod.CONTROL_STATUS, "std_msgs/msg/String",
                {"data": json.dumps({"controller": "lqr", "reason": "ok", "latched": None})}, 0)
        for side in (contract.LIMIT_LEFT, contract.LIMIT_RIGHT):
            w.write_bool(side, 0.0, False)
    return run


def live(out_png, at=5.0):
    import signal
    import subprocess

    with tempfile.TemporaryDirectory() as tmp:
        graph = subprocess.Popen([sys.executable, "-m", "ipb_bringup.cli", "bringup", "sim", "--view", "--lockstep",
                                  "--duration", "20", "--quiet", "--record", str(Path(tmp) / "run.mcap")],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        time.sleep(3.0)
        browser = Browser("http://127.0.0.1:8766/", free_port())
        try:
            assert browser.wait_for("window.ipb && ipb.connected && ipb.x !== null", 90), "no data on the page"
            assert browser.wait_for(f"ipb.stamp - ipb.t0 > {at}", 120)
            browser.screenshot(out_png)
            print(f"{out_png}: {browser.evaluate('JSON.stringify({t: ipb.stamp - ipb.t0, x: ipb.x, theta: ipb.theta})')}")
        finally:
            browser.close()
            graph.send_signal(signal.SIGINT)  # ipb bringup's Ctrl-C: stops the graph, finishes the bag
            graph.wait(timeout=120)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-png", default="docs/img/viewer_page.png")
    ap.add_argument("--live", action="store_true", help="photograph a running ipb bringup sim --view --lockstep")
    args = ap.parse_args()
    if args.live:
        return live(args.out_png)
    rig = load_rig("upgraded")
    geom = scene.BenchGeometry.from_rig(rig)
    with tempfile.TemporaryDirectory() as tmp:
        path = str(Path(tmp) / "balance.mcap")
        run = write_balance(path, rig)
        player = BagPlayer(load_messages(path), rate=1.0)
        srv = ViewerServer(port=0, http_port=0, control=player, geometry=geom)
        browser = Browser(srv.page_url, free_port())
        feed = feedmod.Feed(geom)
        try:
            assert browser.wait_for("window.ipb && ipb.connected && Object.keys(ipb.channels).length > 5", 60)
            time.sleep(1.0)
            player.command("play")
            while player.state()["position"] < AT:
                for t, topic, msg in player.due():
                    srv.publish(feed.handle(topic, msg, t), log_time_ns=int(t * 1e9))
                srv.tick()
                time.sleep(0.01)
            player.command("pause")
            time.sleep(0.5)
            browser.screenshot(args.out_png)
            k = int(np.searchsorted(run.t, player.state()["position"]))
            print(f"{args.out_png}: page at t = {run.t[k]:.2f} s (x {run.measured[k, 0]:+.4f} m, theta "
                  f"{np.degrees(run.measured[k, 1]):.2f} deg); page state {browser.evaluate('JSON.stringify(ipb.drawn)')}")
        finally:
            browser.close()
            srv.close()


if __name__ == "__main__":
    main()
