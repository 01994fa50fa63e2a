"""The lab panel's HTTP routes on a real graph: token, Origin, bad input, a flood, two pages, loopback.

Every refusal is checked on the controller node itself (its parameters, read with rclpy's
parameter client), and the loop is checked still running (voltages keep coming) afterwards.
"""
import json
from concurrent.futures import ThreadPoolExecutor

import psutil
import pytest
from websockets.sync.client import connect

from conftest import non_loopback_sockets, spin_until
from lab_graph import LabGraph

pytestmark = pytest.mark.ros
NODE = "/ipb/ipb_controller"


@pytest.fixture(scope="module")
def graph(tmp_path_factory, ros_env):
    g = LabGraph(ros_env, tmp_path_factory.mktemp("lab_security"))
    try:
        g.wait(lambda s: s["reachable"] and s["law"] == "lqr", 90)
        yield g
    finally:
        g.close()


def _node_params(ros_node, names):
    from rclpy.parameter import parameter_value_to_python
    from rclpy.parameter_client import AsyncParameterClient

    client = AsyncParameterClient(ros_node, NODE)
    assert client.wait_for_services(timeout_sec=20)
    future = client.get_parameters(names)
    assert spin_until(ros_node, future.done, 20)
    return dict(zip(names, (parameter_value_to_python(v) for v in future.result().values)))


def _volts_flowing(ros_node):
    from std_msgs.msg import Float64

    from ipb_msgs import qos

    volts = []
    sub = ros_node.create_subscription(Float64, "/ipb/motor/voltage", lambda m: volts.append(m.data), qos.COMMAND)
    ok = spin_until(ros_node, lambda: len(volts) > 20, 30)
    ros_node.destroy_subscription(sub)
    return ok


WATCHED = ["controller", "lqr.R", "lqr.x_ref", "armed"]


@pytest.mark.parametrize("token, origin", [(None, None), ("wrong-token", None), ("", None),
                                           ("test-token-0123456789", "http://evil.example"),
                                           ("test-token-0123456789", "null")])
def test_without_the_token_or_from_another_origin_403_and_nothing_changes(graph, ros_node, token, origin):
    before = _node_params(ros_node, WATCHED)
    for body in ({"action": "law", "law": "zero"}, {"action": "arm", "armed": False},
                 {"action": "param", "param": "lqr.R", "value": 0.5}, {"action": "tap", "rad_s": 5.0}):
        code, answer = graph.post({"client": "intruder", **body}, token=token, origin=origin)
        assert code == 403 and not answer["ok"], (code, answer)
    assert _node_params(ros_node, WATCHED) == before
    assert "tap" not in graph.log("plant")


BAD = [
    (b'{"client": "c", "action": "param", "param": "lqr.R", "value": NaN}', 400, "finite"),
    (b'{"client": "c", "action": "param", "param": "lqr.R", "value": Infinity}', 400, "finite"),
    (b'{"client": "c", "action": "param", "param": "lqr.R", "value": -Infinity}', 400, "finite"),
    (b'{"client": "c", "action": "param", "param": "lqr.R", "value": "big"}', 400, "number is needed"),
    (b'{"client": "c", "action": "param", "param": "lqr.R", "value": -3.0}', 422, "out of range"),
    (b'{"client": "c", "action": "param", "param": "lqr.Q", "value": [1, 2]}', 422, "Q must be 4"),
    (b'{"client": "c", "action": "param", "param": "rate", "value": 10.0}', 422, "read-only"),
    (b'{"client": "c", "action": "param", "param": "no.such", "value": 1.0}', 400, "has no parameter"),
    (b'{"client": "c", "action": "law", "law": "no_such_law"}', 400, "unknown law"),
    (b'{"client": "c", "action": "setpoint", "x": 7}', 400, "within"),
    (b'{"client": "c", "action": "tap", "rad_s": "hard"}', 400, "must be a number"),
    (b'{"client": "c", "action": ', 400, "malformed JSON"),
    (b'{"client": "c", "action": "param", "param": "lqr.K", "value": [' + b"1," * 9000 + b'1]}', 413, "larger"),
]


@pytest.mark.parametrize("raw, code, words", BAD)
def test_bad_input_is_refused_clearly_and_the_graph_keeps_its_settings(graph, ros_node, raw, code, words):
    before = _node_params(ros_node, WATCHED + ["lqr.Q", "lqr.K"])
    got, answer = graph.post(None, raw=raw)
    assert got == code and words in answer["error"], (got, answer)
    assert _node_params(ros_node, WATCHED + ["lqr.Q", "lqr.K"]) == before
    assert _volts_flowing(ros_node)


def test_a_flood_gets_429s_and_the_last_good_setting_stays(graph, ros_node):
    graph.wait(lambda s: s["holder"] is None, 30)  # an earlier test's lease lapses
    def one(k):  # mostly cheap requests (fast enough to exceed the budget), some parameter sets
        if k % 10:
            return graph.act("claim", client="flooder")[0]
        return graph.act("param", client="flooder", param="lqr.x_ref", value=0.02)[0]

    with ThreadPoolExecutor(32) as pool:  # 32 at once, as a runaway script would
        codes = list(pool.map(one, range(400)))
    assert 429 in codes and 200 in codes and set(codes) <= {200, 429}, codes
    assert _node_params(ros_node, ["lqr.x_ref"])["lqr.x_ref"] == pytest.approx(0.02)
    assert graph.state()["reachable"] and _volts_flowing(ros_node)
    assert graph.wait(lambda s: s["holder"] is None, 30)  # the flooder's lease lapses
    graph.act("param", client="flooder", param="lqr.x_ref", value=0.0)


def test_a_second_page_is_told_who_holds_control_and_takeover(graph):
    graph.wait(lambda s: s["holder"] is None, 30)
    assert graph.act("claim", client="ada", name="Ada")[0] == 200
    code, answer = graph.act("param", client="bob", name="Bob", param="lqr.x_ref", value=0.0)
    assert code == 409 and "held by Ada" in answer["error"]
    assert graph.state()["holder"]["name"] == "Ada"
    assert graph.post({"action": "claim", "client": "bob", "name": "Bob", "takeover": True})[0] == 200
    code, answer = graph.act("param", client="ada", name="Ada", param="lqr.x_ref", value=0.0)
    assert code == 409 and "taken over by Bob" in answer["error"]
    assert graph.act("arm", client="ada", name="Ada", armed=False)[0] == 200  # disarm: never blocked
    assert graph.act("arm", client="bob", name="Bob", armed=True)[0] == 200


def test_watching_is_open_and_nothing_listens_off_loopback(graph):
    state = graph.state()  # no token needed to watch
    assert state["law"] == "lqr" and "token" not in json.dumps(state)
    pids = [p.pid for root in graph.pids() for p in [psutil.Process(root), *psutil.Process(root).children(True)]]
    assert not non_loopback_sockets(pids)
    listening = {c.laddr.ip for pid in pids for c in psutil.Process(pid).net_connections("inet")
                 if c.status == psutil.CONN_LISTEN}
    assert listening and all(ip.startswith("127.") for ip in listening), listening


def test_a_websocket_from_another_origin_is_refused_and_the_page_origin_only_watches(graph):
    """Another site's page gets 403 at the upgrade; the page's own origin gets a server with no
    capability to act (publish, parameters, services)."""
    from websockets.exceptions import InvalidStatus

    with pytest.raises(InvalidStatus) as refused:
        connect(f"ws://127.0.0.1:{graph.port}", subprotocols=["foxglove.sdk.v1"],
                additional_headers={"Origin": "http://evil.example"}, open_timeout=10)
    assert refused.value.response.status_code == 403
    with connect(f"ws://127.0.0.1:{graph.port}", subprotocols=["foxglove.sdk.v1"],
                 additional_headers={"Origin": f"http://127.0.0.1:{graph.http_port}"}, open_timeout=10) as ws:
        info = json.loads(ws.recv(timeout=10))
    assert info["op"] == "serverInfo"
    assert not {"clientPublish", "parameters", "parametersSubscribe", "services"} & set(info.get("capabilities", []))
