"""ipb_bringup.viewer.ws_gate: a WebSocket from another Origin is refused before the Foxglove server."""
import json
import socket

import pytest
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from ipb_bringup.viewer import scene, server
from ipb_bringup.viewer.ws_gate import GateError, admitted, request_origin
from ipb_msgs.rig import load_rig

GEOM = scene.BenchGeometry.from_rig(load_rig("thesis"))
HEAD = b"GET / HTTP/1.1\r\nHost: 127.0.0.1:8765\r\nUpgrade: websocket\r\n"


@pytest.mark.parametrize("head, origin", [
    (HEAD + b"\r\n", None),
    (HEAD + b"Origin: http://127.0.0.1:8766\r\n\r\n", "http://127.0.0.1:8766"),
    (HEAD + b"oRiGiN:   https://app.foxglove.dev  \r\n\r\n", "https://app.foxglove.dev"),
    (HEAD + b"Origin: null\r\n\r\n", "null"),
])
def test_the_origin_header_is_read_whatever_its_case(head, origin):
    assert request_origin(head) == origin


@pytest.mark.parametrize("head", [b"POST / HTTP/1.1\r\n\r\n", b"\x16\x03\x01 tls hello", b"GET /\r\n\r\n",
                                  HEAD + b"Origin: http://a\r\nOrigin: http://b\r\n\r\n"])
def test_what_is_not_one_http_get_with_one_origin_is_refused(head):
    with pytest.raises(GateError):
        request_origin(head)


@pytest.mark.parametrize("origin, ok", [(None, True), ("http://127.0.0.1:8766", True), ("HTTP://127.0.0.1:8766/", True),
                                        ("http://127.0.0.1:8767", False), ("http://evil.example", False),
                                        ("null", False), ("", False)])
def test_admitted_only_without_origin_or_from_an_allowed_one(origin, ok):
    assert admitted(origin, {"http://127.0.0.1:8766"}) is ok


@pytest.fixture
def viewer():
    srv = server.ViewerServer(port=0, http_port=0, geometry=GEOM)
    yield srv
    srv.close()


def _server_info(url, origin=None):
    headers = {"Origin": origin} if origin else None
    with connect(url, subprotocols=["foxglove.sdk.v1"], additional_headers=headers, open_timeout=10) as ws:
        return json.loads(ws.recv(timeout=10))


@pytest.mark.parametrize("origin", ["http://evil.example", "null", "http://127.0.0.1:1"])
def test_a_websocket_from_another_origin_gets_403_and_the_server_serves_on(viewer, origin):
    url = f"ws://127.0.0.1:{viewer.port}"
    with pytest.raises(InvalidStatus) as refused:
        _server_info(url, origin)
    assert refused.value.response.status_code == 403
    assert b"refused" in refused.value.response.body
    assert viewer.gate.refused == 1
    # the page's own origin, Foxglove's web app and a program without Origin still connect
    for allowed in [*sorted(viewer.page_origins), "https://app.foxglove.dev", None]:
        assert _server_info(url, allowed)["op"] == "serverInfo"


def test_garbage_and_a_silent_client_do_not_stop_the_gate(viewer):
    with socket.create_connection(("127.0.0.1", viewer.port), timeout=10) as s:
        s.sendall(b"\x00\x01garbage\r\n\r\n")
        assert s.recv(100) == b""  # closed
    silent = socket.create_connection(("127.0.0.1", viewer.port), timeout=10)
    try:
        assert _server_info(f"ws://127.0.0.1:{viewer.port}", sorted(viewer.page_origins)[0])["op"] == "serverInfo"
    finally:
        silent.close()


def test_the_page_is_told_the_gates_port_not_the_sdk_servers():
    srv = server.ViewerServer(host="127.0.0.1", port=0, http_port=0, geometry=GEOM)
    try:
        assert srv.port != srv.ws.port  # the advertised port is the gate's
        assert json.loads(urllib_get(f"http://127.0.0.1:{srv.http_port}/config.json"))["ws_url"] == \
            f"ws://127.0.0.1:{srv.port}"
    finally:
        srv.close()


def urllib_get(url):
    import urllib.request

    with urllib.request.urlopen(url, timeout=10) as r:
        return r.read()
