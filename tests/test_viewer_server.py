"""ipb_bringup.viewer.server + feed without ROS: channels over the Foxglove WebSocket, the page over HTTP."""
import json
import math
import socket
import types
import urllib.request

import numpy as np
import pytest

from ipb_bringup.viewer import feed, scene, server
from ipb_msgs import contract
from ipb_msgs.rig import load_rig
from viewer_client import FoxgloveClient

GEOM = scene.BenchGeometry.from_rig(load_rig("thesis"))


def joint_state(t, x, theta):
    sec, nsec = divmod(int(round(t * 1e9)), 1_000_000_000)
    return types.SimpleNamespace(name=["cart", "pendulum"], position=[x, theta], velocity=[0.0, 0.0],
                                 header=types.SimpleNamespace(stamp=types.SimpleNamespace(sec=sec, nanosec=nsec)))


@pytest.fixture
def viewer():
    srv = server.ViewerServer(port=0, http_port=0, geometry=GEOM)
    yield srv, feed.Feed(GEOM)
    srv.close()


def publish_swing(srv, fd, n=50, rate=500.0, extra=()):
    for k in range(n):
        t = k / rate
        srv.publish(fd.handle(contract.JOINT_STATES, joint_state(t, 0.1 * math.sin(t), math.pi + 0.1 * t)))
        srv.publish(fd.handle(contract.MOTOR_VOLTAGE, types.SimpleNamespace(data=1.5), t))
    for topic, msg in extra:
        srv.publish(fd.handle(topic, msg))


def test_binds_loopback_and_serves_a_self_contained_page(viewer):
    srv, _ = viewer
    assert srv.host == "127.0.0.1"
    html = urllib.request.urlopen(srv.page_url, timeout=10).read().decode()
    assert "<canvas" in html and "http://" not in html.replace("http://\" +", "") and "https://" not in html
    assert "<script src" not in html and "<link" not in html  # nothing loaded from elsewhere
    cfg = json.loads(urllib.request.urlopen(srv.page_url + "config.json", timeout=10).read())
    assert cfg["ws_url"] == f"ws://127.0.0.1:{srv.port}" and cfg["geometry"]["rod"] == pytest.approx(0.517)


def test_client_reads_the_channels_and_decodes_the_scene(viewer):
    srv, fd = viewer
    client = FoxgloveClient(f"ws://127.0.0.1:{srv.port}")
    topics = [contract.JOINT_STATES, contract.MOTOR_VOLTAGE, feed.SCENE, feed.TF, feed.CONTROL_STATUS]
    assert client.pump(10, lambda: all(t in client.channels for t in topics))
    assert client.channels[feed.SCENE]["schemaName"] == "foxglove.SceneUpdate"
    assert client.channels[contract.JOINT_STATES]["schemaName"] == "ipb.JointState"
    client.subscribe(topics)
    client.pump(1.0)  # the subscription reaches the server
    status = types.SimpleNamespace(data=json.dumps({"controller": "lqr", "reason": "limit_left", "latched": True}))
    publish_swing(srv, fd, extra=[(feed.CONTROL_STATUS, status)])
    assert client.pump(10, lambda: len(client.messages.get(feed.SCENE, [])) >= 3
                       and client.messages.get(feed.CONTROL_STATUS))
    js = [m for _, m in client.messages[contract.JOINT_STATES]]
    assert len(js) == 50 and js[-1]["x"] == pytest.approx(0.1 * math.sin(49 / 500))
    assert len(client.messages[feed.SCENE]) == 6  # 50 samples at 500 Hz = 98 ms of stamps: 60 Hz -> 6
    last = client.messages[feed.SCENE][-1][1]
    bob = next(e for e in last.entities if e.id == "pendulum").spheres[0].pose.position
    tf = client.messages[feed.TF][-1][1].transforms[0]
    theta = math.pi + 0.1 * 45 / 500  # the 6th scene is the sample at k = 45
    assert tf.translation.x == pytest.approx(0.1 * math.sin(45 / 500))
    assert (bob.x, bob.z) == pytest.approx((0.517 * math.sin(theta), -0.517 * math.cos(theta)))
    words = client.messages[feed.CONTROL_STATUS][-1][1]["words"]
    assert "left limit switch" in words and "TRIP LATCHED" in words
    client.close()


def test_ten_clients_a_dropped_one_and_garbage_do_not_stop_the_server(viewer):
    srv, fd = viewer
    clients = [FoxgloveClient(f"ws://127.0.0.1:{srv.port}") for _ in range(10)]
    for c in clients:
        assert c.pump(10, lambda c=c: contract.JOINT_STATES in c.channels)
        c.subscribe([contract.JOINT_STATES])
    clients[0].ws.send("{not json")
    clients[1].ws.send(b"\x99\x00garbage")
    clients[2].ws.send(json.dumps({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": 99999}]}))
    raw = socket.create_connection(("127.0.0.1", srv.port), timeout=5)  # not even a WebSocket handshake
    raw.sendall(b"GET / HTTP/1.1\r\n\r\n" + bytes(range(256)))
    raw.close()
    clients[3].ws.socket.close()  # vanishes without a close frame
    for c in clients:
        c.pump(0.3)
    publish_swing(srv, fd, n=20)
    for c in clients[4:]:
        assert c.pump(10, lambda c=c: len(c.messages.get(contract.JOINT_STATES, [])) >= 20)
    late = FoxgloveClient(f"ws://127.0.0.1:{srv.port}")  # still accepting
    assert late.pump(10, lambda: feed.SCENE in late.channels)
    for c in clients[4:] + [late]:
        c.close()


def test_latched_facts_reach_a_client_that_connects_later(viewer):
    srv, fd = viewer
    srv.publish(fd.handle(contract.LIMIT_RIGHT, types.SimpleNamespace(data=True)))
    client = FoxgloveClient(f"ws://127.0.0.1:{srv.port}")
    assert client.pump(10, lambda: contract.LIMIT_RIGHT in client.channels)
    client.subscribe([contract.LIMIT_RIGHT])

    def got():
        srv.tick()
        return client.messages.get(contract.LIMIT_RIGHT)
    assert client.pump(10, got)
    assert client.messages[contract.LIMIT_RIGHT][0][1] == {"pressed": True}
    client.close()


def test_camera_frames_go_out_as_jpeg_only_when_asked(viewer):
    srv, fd = viewer
    frame = np.zeros((72, 128, 3), np.uint8)
    frame[20:40, 30:60] = (200, 60, 20)
    img = types.SimpleNamespace(height=72, width=128, encoding="bgr8", step=384, data=frame.tobytes(),
                                header=joint_state(0.5, 0, 0).header)
    client = FoxgloveClient(f"ws://127.0.0.1:{srv.port}")
    assert client.pump(10, lambda: feed.IMAGE in client.channels)
    client.subscribe([feed.IMAGE])
    client.pump(1.0)
    srv.publish(fd.handle(contract.VISION_OVERLAY, img))
    assert client.pump(10, lambda: client.messages.get(feed.IMAGE))
    msg = client.messages[feed.IMAGE][0][1]
    assert msg.format == "jpeg" and msg.data[:2] == b"\xff\xd8"
    client.close()


@pytest.mark.parametrize("topic,msg", [
    (contract.JOINT_STATES, types.SimpleNamespace(name=["cart"], position=[0.1], velocity=[], header=None)),
    (contract.MOTOR_VOLTAGE, types.SimpleNamespace(data="x")),
    (feed.CONTROL_STATUS, types.SimpleNamespace(data="{broken")),
    ("/not/a/viewer/topic", object()),
])
def test_malformed_messages_are_skipped_and_counted(topic, msg):
    fd = feed.Feed(GEOM)
    assert fd.handle(topic, msg) == []
    assert fd.counts.get("malformed", 0) == (0 if topic.startswith("/not") else 1)


def _kv(**values):
    return [types.SimpleNamespace(key=k, value=v) for k, v in values.items()]


@pytest.mark.parametrize("msg,latched", [
    (types.SimpleNamespace(data=json.dumps({"controller": "pid", "reason": "soft_limit", "latched": "soft_limit"})),
     True),
    (types.SimpleNamespace(level=b"\x02", message="soft_limit", name="controller",
                           values=_kv(controller="pid", reason="soft_limit", latched="soft_limit", error="")), True),
    (types.SimpleNamespace(level=0, message="ok", name="controller",
                           values=_kv(controller="pid", reason="ok", latched="None", error="")), False),
])
def test_status_as_json_string_or_diagnostic_status_in_words(msg, latched):
    (channel, data), = feed.Feed(GEOM).handle(feed.CONTROL_STATUS, msg)
    assert data["controller"] == "pid"
    assert ("TRIP LATCHED" in data["words"]) == latched
    assert ("soft track limit" in data["words"]) == latched


def test_diagnostics_are_served_as_plain_json():
    array = types.SimpleNamespace(status=[types.SimpleNamespace(
        name="ipb_vision/tracker", level=b"\x01", message="re-acquired: coupler 12.0 mm off the track line",
        values=_kv(reacquisitions="1"))])
    (channel, data), = feed.Feed(GEOM).handle(feed.DIAGNOSTICS, array)
    assert data["status"][0] == {"name": "ipb_vision/tracker", "level": 1,
                                 "message": "re-acquired: coupler 12.0 mm off the track line",
                                 "values": {"reacquisitions": "1"}}
    json.dumps(data)


def test_nothing_is_built_for_channels_nobody_subscribes_to():
    fd = feed.Feed(GEOM)
    asked = []

    def nobody(channel):
        asked.append(channel)
        return False
    assert fd.joint(contract.JOINT_STATES, 1.0, (0.1, math.pi), (0.0, 0.0), nobody) == []
    assert fd.voltage(2.5, 1.0, nobody) == []
    assert {contract.JOINT_STATES, feed.PAGE, feed.SCENE, contract.MOTOR_VOLTAGE} <= set(asked)
    # the page's frame still carries that sample and voltage when a page comes (the flush)
    assert fd.page_flush() == [(feed.PAGE, {"timestamp": {"sec": 1, "nsec": 0}, "x": 0.1, "theta": math.pi,
                                            "theta_deg": 180.0, "voltage": 2.5})]


def test_the_page_gets_one_frame_per_page_period_and_the_last_sample_of_a_burst():
    fd = feed.Feed(GEOM, page_rate=50.0)
    pages = []
    for k in range(100):  # 0.2 s at 500 Hz
        items = fd.joint(contract.JOINT_STATES, k / 500.0, (0.001 * k, math.pi), None, lambda c: c == feed.PAGE)
        pages += [p for c, p in items if c == feed.PAGE]
    gaps = np.diff([p["x"] for p in pages]) / 0.001  # samples between frames (500 Hz / 50 Hz = 10)
    assert len(pages) == 10 and pages[0]["x"] == 0.0 and set(np.round(gaps)) <= {10, 11}
    last = fd.page_flush()  # the timer's flush: the newest sample, once
    assert last[0][1]["x"] == pytest.approx(0.099) and fd.page_flush() == []


def test_a_joint_sample_without_rates_has_null_rates_for_json():
    fd = feed.Feed(GEOM)
    (_, payload), = [i for i in fd.joint(contract.JOINT_STATES, 0.5, (0.0, 3.0), (math.nan, math.nan),
                                         lambda c: c == contract.JOINT_STATES)]
    assert payload["x_dot"] is None and payload["theta_dot"] is None
    json.dumps(payload, allow_nan=False)
