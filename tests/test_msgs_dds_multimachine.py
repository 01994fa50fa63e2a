"""The shipped multi-machine Fast DDS profile: bench-network UDP only; the default stays loopback."""
import ipaddress
import xml.etree.ElementTree as ET

from ipb_msgs import dds

NS = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}


def _addresses(path):
    root = ET.parse(path).getroot()
    return [a.text for a in root.iter(f"{{{NS['f']}}}address")], root


def test_multimachine_profile_uses_only_the_benchmark_range_over_udp():
    addresses, root = _addresses(dds.multimachine_profile_path())
    net = ipaddress.ip_network("198.18.0.0/15")
    assert addresses and all(ipaddress.ip_address(a) in net for a in addresses)
    types = [t.text for t in root.iter(f"{{{NS['f']}}}type")]
    assert types == ["UDPv4"]  # no shared memory: every sample crosses the network
    assert root.find(".//f:useBuiltinTransports", NS).text == "false"


def test_default_profile_stays_loopback_only(monkeypatch):
    monkeypatch.delenv(dds.SWITCH_ENV, raising=False)
    env = dds.loopback_env({})
    addresses, _ = _addresses(env[dds.PROFILE_ENV])
    assert env[dds.PROFILE_ENV] == dds.profile_path() and set(addresses) == {"127.0.0.1"}


def test_switch_selects_the_multimachine_profile():
    env = dds.loopback_env({dds.SWITCH_ENV: dds.multimachine_profile_path()})
    assert env[dds.PROFILE_ENV] == dds.multimachine_profile_path()
