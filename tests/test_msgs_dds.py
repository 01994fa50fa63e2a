"""The loopback Fast DDS profile and the environment ipb starts ROS processes with."""
import xml.etree.ElementTree as ET

import pytest

from ipb_msgs import dds

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def test_profile_is_loopback_udp_plus_shm_without_builtin_transports():
    root = ET.parse(dds.profile_path()).getroot()
    kinds = {d.findtext("f:transport_id", namespaces=NS): d.findtext("f:type", namespaces=NS)
             for d in root.iterfind(".//f:transport_descriptor", NS)}
    assert sorted(kinds.values()) == ["SHM", "UDPv4"]
    udp = [d for d in root.iterfind(".//f:transport_descriptor", NS)
           if d.findtext("f:type", namespaces=NS) == "UDPv4"][0]
    assert [a.text for a in udp.iterfind("f:interfaceWhiteList/f:address", NS)] == ["127.0.0.1"]
    part = root.find(".//f:participant", NS)
    assert part.get("is_default_profile") == "true"
    assert part.findtext(".//f:useBuiltinTransports", namespaces=NS) == "false"
    assert sorted(t.text for t in part.iterfind(".//f:userTransports/f:transport_id", NS)) == sorted(kinds)
    peers = [a.text for a in part.iterfind(".//f:initialPeersList//f:address", NS)]
    assert peers == ["127.0.0.1"]


def test_env_sets_profile_and_drops_discovery_range():
    env = dds.loopback_env({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PATH": "/bin"}, domain_id=42)
    assert env["FASTRTPS_DEFAULT_PROFILES_FILE"] == dds.profile_path()
    assert env["ROS_DOMAIN_ID"] == "42"
    assert env["RMW_IMPLEMENTATION"] == "rmw_fastrtps_cpp"
    assert "ROS_AUTOMATIC_DISCOVERY_RANGE" not in env


def test_profile_can_be_switched_off_or_replaced():
    off = dds.loopback_env({"IPB_DDS_PROFILE": "off"})
    assert "FASTRTPS_DEFAULT_PROFILES_FILE" not in off
    other = dds.loopback_env({"IPB_DDS_PROFILE": "/etc/my.xml"})
    assert other["FASTRTPS_DEFAULT_PROFILES_FILE"] == "/etc/my.xml"


_PARTICIPANT = """
import os, sys, time
from ipb_msgs.dds import apply_loopback_env
apply_loopback_env()
import rclpy
rclpy.init()
prefix, n, stop = sys.argv[1], int(sys.argv[2]), sys.argv[3]
node = rclpy.create_node(f"{prefix}_{sys.argv[4]}")
end, said = time.monotonic() + 40.0, False
while time.monotonic() < end and not os.path.exists(stop):
    rclpy.spin_once(node, timeout_sec=0.1)
    seen = sorted(x for x in node.get_node_names() if x.startswith(prefix))
    if not said and (len(seen) == n or time.monotonic() > end - 15.0):
        print(len(seen), flush=True)
        said = True
"""


@pytest.mark.ros
def test_seven_participants_all_discover_each_other(tmp_path):
    """No multicast on loopback: unicast discovery must reach participant IDs beyond Fast DDS's
    default 4 (the 5th and 6th process of a graph never matched each other before)."""
    import os
    import subprocess
    import sys

    n = 7
    prefix = f"disc{os.getpid()}"
    env = dds.loopback_env(domain_id=101 + (os.getpid() + 57) % 115)
    stop = tmp_path / "stop"
    procs = [subprocess.Popen([sys.executable, "-c", _PARTICIPANT, prefix, str(n), str(stop), str(k)],
                              env=env, stdout=subprocess.PIPE, text=True) for k in range(n)]
    try:
        counts = [int(p.stdout.readline() or 0) for p in procs]
    finally:
        stop.touch()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
    assert counts == [n] * n


def test_profile_tunes_the_motor_command_writer_by_its_topic_name():
    """rmw_fastrtps applies a data_writer profile named like the ROS topic: it must name the real one."""
    from ipb_msgs import contract

    root = ET.parse(dds.profile_path()).getroot()
    writers = {w.get("profile_name"): w for w in root.iterfind("f:data_writer", NS)}
    assert set(writers) == {contract.MOTOR_VOLTAGE}
    w = writers[contract.MOTOR_VOLTAGE]
    assert w.findtext("f:qos/f:disable_heartbeat_piggyback", namespaces=NS) == "true"
    nack = w.find("f:times/f:nackSupressionDuration", NS)
    seconds = int(nack.findtext("f:sec", namespaces=NS)) + int(nack.findtext("f:nanosec", namespaces=NS)) * 1e-9
    assert 0 < seconds < 1
