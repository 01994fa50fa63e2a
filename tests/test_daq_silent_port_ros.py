"""The DAQ bridge on a port that opens but never speaks: its diagnostics say ERROR, not OK."""
import os
import pty

import pytest

from conftest import spin_until
from ipb_bringup.graph import Graph, NodeSpec

pytestmark = pytest.mark.ros


def test_open_but_silent_port_is_an_error(tmp_path, ros_node):
    from diagnostic_msgs.msg import DiagnosticArray

    master, slave = pty.openpty()  # nobody writes to the master: the port is open and silent
    link = tmp_path / "silent"
    os.symlink(os.ttyname(slave), link)
    diags = []
    ros_node.create_subscription(
        DiagnosticArray, "/ipb/daq/diagnostics",
        lambda m: diags.append((m.status[0].level, m.status[0].message,
                                {kv.key: kv.value for kv in m.status[0].values})), 10)
    try:
        with Graph([NodeSpec("ipb_daq", "bridge", {"port": str(link), "rig": "thesis"})],
                   log_dir=str(tmp_path / "logs")):
            assert spin_until(ros_node, lambda: len(diags) >= 4, timeout=60.0), diags
    finally:
        os.close(master)
        os.close(slave)
    connected = [d for d in diags if d[2]["connected"] == "True"]
    assert connected and all(level != b"\x00" for level, _, _ in connected)  # never OK
    assert all(text.startswith("DAQ port open but silent: no telemetry") for _, text, _ in connected)
    assert any("no telemetry for" in text for _, text, _ in connected)
