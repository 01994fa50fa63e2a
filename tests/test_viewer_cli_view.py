"""``ipb view REC.mcap``: a bag played into the viewer, driven like the page drives it (HTTP), read back."""
import json
import math
import subprocess
import sys
import time
import urllib.request

import pytest

from chromium_cdp import Browser, available, free_port
from ipb_bringup import cli_bringup
from ipb_msgs import bag, contract
from viewer_client import FoxgloveClient


def _bag(path, seconds=4.0, rate=100.0):
    """Only joint states and voltage (a bag with some of the viewer's topics)."""
    with bag.BagWriter(str(path)) as w:
        for k in range(int(seconds * rate)):
            t = 100.0 + k / rate
            w.write_joint_state(contract.JOINT_STATES, t, [0.3 * math.sin(t), math.pi])
            w.write_float64(contract.MOTOR_VOLTAGE, t, 2.0)
    return path


def _post(url, **body):
    req = urllib.request.Request(url, data=json.dumps(body).encode(), method="POST")
    return json.loads(urllib.request.urlopen(req, timeout=10).read())


def _get(url):
    return json.loads(urllib.request.urlopen(url, timeout=10).read())


@pytest.fixture
def view(tmp_path):
    port, http = free_port(), free_port()
    proc = subprocess.Popen([sys.executable, "-m", "ipb_bringup.cli", "view", str(_bag(tmp_path / "run.mcap")),
                             "--port", str(port), "--http-port", str(http), "--paused", "--stop-after", "90"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    base = f"http://127.0.0.1:{http}/"
    for _ in range(300):
        try:
            _get(base + "playback")
            break
        except OSError:
            assert proc.poll() is None, proc.stderr.read()
            time.sleep(0.1)
    yield proc, port, base
    proc.terminate()
    proc.wait(timeout=20)


def test_play_pause_rate_seek_over_http_and_the_client_sees_the_bag(view):
    proc, port, base = view
    state = _get(base + "playback")
    assert not state["playing"] and state["start"] == pytest.approx(100.0) and state["end"] == pytest.approx(103.99)
    client = FoxgloveClient(f"ws://127.0.0.1:{port}")
    assert client.pump(20, lambda: contract.JOINT_STATES in client.channels)
    client.subscribe([contract.JOINT_STATES, contract.MOTOR_VOLTAGE])
    client.pump(0.5)
    _post(base + "playback", cmd="rate", value=4.0)
    assert _post(base + "playback", cmd="play")["playing"]
    assert client.pump(30, lambda: len(client.messages.get(contract.JOINT_STATES, [])) >= 100)
    first = client.messages[contract.JOINT_STATES][0][1]
    t0 = first["timestamp"]["sec"] + first["timestamp"]["nsec"] * 1e-9
    assert first["x"] == pytest.approx(0.3 * math.sin(t0))
    paused = _post(base + "playback", cmd="pause")
    assert not paused["playing"]
    assert _post(base + "playback", cmd="seek", value=101.0)["position"] == pytest.approx(101.0)
    assert _get(base + "playback")["position"] == pytest.approx(101.0)  # stays while paused
    with pytest.raises(urllib.error.HTTPError):
        _post(base + "playback", cmd="explode")  # a bad command: 400, the player goes on
    assert proc.poll() is None
    client.close()


@pytest.mark.skipif(not available(), reason="chromium not installed")
def test_the_page_shows_the_playback_controls_and_follows_the_bag(view):
    _, _, base = view
    browser = Browser(base, free_port())
    try:
        assert browser.wait_for("window.ipb && ipb.connected && ipb.playback !== undefined", 40)
        assert browser.evaluate("getComputedStyle(document.getElementById('playback')).display") == "block"
        browser.evaluate("document.getElementById('play').click()")
        assert browser.wait_for("ipb.playback.playing && ipb.x !== null && ipb.drawn !== null", 30)
        x, stamp = browser.evaluate("[ipb.x, ipb.stamp]")
        assert x == pytest.approx(0.3 * math.sin(stamp), abs=1e-6)
        assert browser.wait_for("parseInt(document.getElementById('slider').value) > 0", 20)
    finally:
        browser.close()


def test_a_bag_without_viewer_topics_is_a_one_line_error(tmp_path):
    path = tmp_path / "other.mcap"
    with bag.BagWriter(str(path)) as w:
        w.write_float64("/something/else", 1.0, 1.0)
    res = subprocess.run([sys.executable, "-m", "ipb_bringup.cli", "view", str(path), "--stop-after", "1"],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and res.stderr.startswith("ipb view: error:") and "nothing to play" in res.stderr


def test_bringup_view_adds_the_viewer_node():
    import argparse
    parser = argparse.ArgumentParser()
    cli_bringup.add_arguments(parser)
    plain = cli_bringup.graph_nodes(parser.parse_args(["sim"]), "out/x.mcap")
    viewed = cli_bringup.graph_nodes(parser.parse_args(["sim", "--view", "--vision"]), "out/x.mcap")
    assert "viewer" not in [n.executable for n in plain]
    assert [n.executable for n in viewed][0] == "viewer"
    plant = next(n for n in viewed if n.executable == "plant")
    assert plant.parameters["wait_for_subscribers"] == next(
        n for n in plain if n.executable == "plant").parameters["wait_for_subscribers"] + 1
    assert next(n for n in viewed if n.executable == "tracker").parameters["overlay_every"] == 6
    hil = cli_bringup.graph_nodes(parser.parse_args(["hil", "--view"]), "out/x.mcap")
    assert "viewer" in [n.executable for n in hil]


def test_bringup_view_refuses_a_busy_port_before_starting_anything():
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(ValueError, match=f"127.0.0.1:{port} is in use"):
            cli_bringup.check_ports_free("127.0.0.1", [port])
    cli_bringup.check_ports_free("127.0.0.1", [port])  # free again
