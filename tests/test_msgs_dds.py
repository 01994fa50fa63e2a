"""The loopback Fast DDS profile and the environment ipb starts ROS processes with."""
import xml.etree.ElementTree as ET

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
