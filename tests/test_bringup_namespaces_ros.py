"""Two simulated benches side by side in two namespaces, without crosstalk.

Bench A's controller pushes +1 V, bench B's -1 V (open-loop steps, hanging pendulums: no
balancing to go wrong on a busy machine).  Each plant must move its cart the way its own
controller pushes, each command topic must carry only its own bench's voltages, and nothing
may appear under the default /ipb namespace.
"""
import pytest

from conftest import spin_until
from ipb_bringup.graph import Graph, NodeSpec

pytestmark = pytest.mark.ros


def _bench(ns, volts):
    plant = NodeSpec("ipb_sim", "plant", {"rig": "thesis", "wait_for_command": True}, namespace=ns)
    control = NodeSpec("ipb_control", "controller", {"rig": "thesis", "controller": "profile",
                                                     "profile.kind": "step", "profile.amplitude": volts},
                       namespace=ns)
    return [plant, control]


def test_two_benches_in_two_namespaces(ros_node):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64

    from ipb_msgs import qos

    x = {"/bench_a": [], "/bench_b": []}
    volts = {"/bench_a": [], "/bench_b": []}
    for ns in x:
        ros_node.create_subscription(JointState, f"{ns}/joint_states",
                                     lambda m, ns=ns: x[ns].append(m.position[0]), qos.SENSOR)
        ros_node.create_subscription(Float64, f"{ns}/motor/voltage",
                                     lambda m, ns=ns: volts[ns].append(m.data), qos.COMMAND)
    with Graph(_bench("/bench_a", 1.0) + _bench("/bench_b", -1.0)) as graph:
        # moved, and this node heard each bench's commands (its subscriptions match late on a busy machine)
        moved = lambda: (all(len(v) > 200 and abs(v[-1] - v[0]) > 0.01 for v in x.values())  # noqa: E731
                         and all(len(v) > 10 for v in volts.values()))
        assert spin_until(ros_node, moved, timeout=60.0), ({k: len(v) for k, v in x.items()},
                                                           {k: len(v) for k, v in volts.items()}, graph.failed())
        default_ns = ros_node.get_publishers_info_by_topic("/ipb/joint_states")
        commanders = {ns: len(ros_node.get_publishers_info_by_topic(f"{ns}/motor/voltage")) for ns in x}
    assert x["/bench_a"][-1] > x["/bench_a"][0] + 0.01  # pushed to +x by its own +1 V
    assert x["/bench_b"][-1] < x["/bench_b"][0] - 0.01  # and B to -x by its -1 V
    assert set(volts["/bench_a"]) <= {0.0, 1.0} and 1.0 in volts["/bench_a"]
    assert set(volts["/bench_b"]) <= {0.0, -1.0} and -1.0 in volts["/bench_b"]
    assert commanders == {"/bench_a": 1, "/bench_b": 1}
    assert default_ns == []
