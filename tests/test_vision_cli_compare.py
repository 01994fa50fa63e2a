"""``ipb compare`` on a bag whose vision comes from rendered + tracked frames with an injected lag."""
import json
import math

import numpy as np
import pytest

from ipb_bringup.cli import main as ipb_main
from ipb_msgs.bag import BagWriter
from ipb_msgs import contract
from ipb_sim.camera import model, render
from ipb_vision import config, tracker

LAG = 0.05  # injected: the frame stamped t shows the bench at t - LAG [s]
FPS = 60.0
TICK = 2 * math.pi / 10000


def motion(t):
    """``[x, theta, x_dot, theta_dot]``: cart across all three regions, a 250 deg/s swing."""
    w = 2 * math.pi * 0.9
    amp = math.radians(250.0) / w
    return np.array([0.45 * np.sin(1.1 * t), amp * np.sin(w * t), 0.495 * np.cos(1.1 * t), amp * w * np.cos(w * t)])


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("bag") / "rec.mcap"
    cam = render.BenchRenderer(model.load_setup(), seed=9)
    trk = tracker.MarkerTracker(config.load_config())
    frame = np.empty(cam.shape, np.uint8)
    with BagWriter(path) as writer:
        for t in np.arange(0.0, 5.0, 0.002):
            q = motion(t)[:2]
            writer.write_joint_state(contract.JOINT_STATES, t, [round(q[0] * 1e5) / 1e5, round(q[1] / TICK) * TICK])
        for t in np.arange(0.0, 5.0, 1.0 / FPS):
            cam.render(motion(t - LAG), t=t, out=frame)
            res = trk.process(frame)
            if res.ok:
                writer.write_joint_state(contract.VISION_JOINT_STATES, t, [res.x, res.theta])
    return path


def _run(argv):
    """Run ``ipb compare`` through the one CLI error handler."""
    return ipb_main(["compare", *argv])


def test_compare_finds_the_injected_lag_and_writes_the_report(bag, tmp_path, capsys):
    out_json, report = tmp_path / "s.json", tmp_path / "report"
    assert _run([str(bag), "--json", str(out_json), "--report", str(report)]) == 0
    summary = json.loads(out_json.read_text())
    assert summary["lag_s"]["used"] == pytest.approx(LAG, abs=1.0 / FPS)
    assert summary["lag_s"]["used"] == pytest.approx(LAG, abs=0.002)  # in fact far better than a frame
    comp = summary["angle_error_deg"]["compensated"]
    assert comp["n"] > 250 and comp["mean_abs"] < 0.3 and comp["p95"] < 0.8
    assert summary["angle_error_deg"]["uncompensated"]["mean_abs"] > 5 * comp["mean_abs"]
    assert all(summary["regions"][r]["angle_error_deg"]["n"] > 30 for r in ("left", "centre", "right"))
    page = (report / "index.html").read_text()
    assert page.count("data:image/png;base64,") == 6
    assert all((report / f"{name}.png").stat().st_size > 5000 for name in
               ("overlay", "error_time", "histogram", "latency_curve", "xcorr", "regions"))
    assert "lag of vision behind encoders" in capsys.readouterr().out


@pytest.mark.parametrize("argv,message", [
    (["missing.mcap"], "missing.mcap"),
    (["BAG", "--vision-topic", "/nope"], "/nope"),
    (["BAG", "--max-lag", "0"], "must be positive"),
])
def test_bad_input_is_one_line_error(bag, capsys, argv, message):
    argv = [str(bag) if a == "BAG" else a for a in argv]
    assert _run(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("ipb compare: error:") and message in err and err.count("\n") == 1


def test_not_a_bag_is_one_line_error(tmp_path, capsys):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not an mcap file" * 10)
    assert _run([str(junk)]) == 2
    assert capsys.readouterr().err.startswith("ipb compare: error:")
