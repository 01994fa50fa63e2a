"""``ipb bringup``'s checks before any node starts (ipb_bringup.bringup_checks).

Each bad value gives exit 2 and one ``ipb bringup: error:`` line naming the
option, in-process and before a process is spawned (``Graph.start`` is
replaced by one that fails the test).
"""
import math
import os
import pty

import pytest

from ipb_bringup import bringup_checks, graph
from ipb_bringup.cli import main as ipb_main
from ipb_msgs.errors import IpbError, UsageError


@pytest.fixture
def no_graph(monkeypatch):
    def refuse(self):
        raise AssertionError("a node was started for bad input")

    monkeypatch.setattr(graph.Graph, "start", refuse)


BAD = [
    (["--rate", "0"], "--rate 0.0"), (["--rate", "nan"], "--rate nan"), (["--rate", "1e9"], "--rate 1000000000.0"),
    (["--controller-rate", "-5"], "--controller-rate"), (["--controller", "nosuch"], "unknown controller 'nosuch'"),
    (["--rig", "nosuch"], "nosuch"), (["--theta0", "nan"], "--theta0 nan"), (["--hanging", "inf"], "--hanging"),
    (["--initial-state", "nan,0,0,0"], "--initial-state"), (["--initial-state", "1,2"], "--initial-state"),
    (["--start-timeout", "0"], "--start-timeout"), (["--domain-id", "999"], "--domain-id 999"),
    (["--domain-id", "-1"], "--domain-id -1"), (["--duration", "-1"], "--duration -1.0"),
    (["--duration", "nan"], "--duration nan"), (["--camera-lag", "-1"], "--camera-lag"),
    (["--param", "controller:x=[1,"], "not a valid list"), (["--param", "nonode:x=1"], "--param"),
]


@pytest.mark.parametrize("extra, named", BAD, ids=[" ".join(b[0]) for b in BAD])
def test_bad_value_is_one_line_and_exit_2_before_any_node(extra, named, tmp_path, capfd, no_graph):
    code = ipb_main(["bringup", "sim", "--record", str(tmp_path / "r.mcap"), *extra])
    out, err = capfd.readouterr()
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2 and len(lines) == 1, err
    assert lines[0].startswith("ipb bringup: error: ") and named in lines[0]
    assert list(tmp_path.iterdir()) == []  # no log folder, no bag


def test_hil_port_that_does_not_exist_is_named(tmp_path, capfd, no_graph):
    code = ipb_main(["bringup", "hil", "--port", "/dev/ttyNOPE0", "--record", str(tmp_path / "r.mcap")])
    err = capfd.readouterr().err
    assert code == 2 and err.strip() == "ipb bringup: error: --port /dev/ttyNOPE0: No such file or directory"


def test_hil_port_that_is_a_regular_file_is_refused(tmp_path):
    (tmp_path / "port").write_text("")
    with pytest.raises(bringup_checks.BringupError, match="not a serial port"):
        bringup_checks.check_port(str(tmp_path / "port"))


def test_a_pty_is_a_serial_port():
    master, slave = pty.openpty()
    try:
        bringup_checks.check_port(os.ttyname(slave))
    finally:
        os.close(master)
        os.close(slave)


def test_existing_bag_is_refused_and_left_unchanged(tmp_path, capfd, no_graph):
    old = tmp_path / "old.mcap"
    old.write_bytes(b"an earlier run")
    code = ipb_main(["bringup", "sim", "--record", str(old)])
    err = capfd.readouterr().err
    assert code == 2 and "already exists" in err and len(err.strip().splitlines()) == 1
    assert old.read_bytes() == b"an earlier run"


def test_record_under_a_file_is_refused(tmp_path):
    (tmp_path / "f").write_text("")
    with pytest.raises(bringup_checks.BringupError, match="is not a folder"):
        bringup_checks.check_record(str(tmp_path / "f" / "sub" / "r.mcap"))


def test_record_in_a_folder_still_to_make_is_fine(tmp_path):
    bringup_checks.check_record(str(tmp_path / "a" / "b" / "r.mcap"))
    assert not (tmp_path / "a").exists()  # checked, not made


@pytest.mark.parametrize("value, low, high, low_open, ok", [
    (1.0, 0.0, 2.0, True, True), (0.0, 0.0, None, True, False), (0.0, 0.0, None, False, True),
    (2.0, 0.0, 2.0, True, True), (2.5, 0.0, 2.0, True, False), (math.inf, None, None, True, False),
    (-math.inf, None, None, True, False), (math.nan, None, None, True, False), (-3.0, None, None, True, True)])
def test_finite_bounds(value, low, high, low_open, ok):
    if ok:
        assert bringup_checks.finite("--x", value, low, high, low_open) == value
    else:
        with pytest.raises(bringup_checks.BringupError, match=r"^--x "):
            bringup_checks.finite("--x", value, low, high, low_open)


def test_bringup_error_is_an_ipb_usage_error():
    assert issubclass(bringup_checks.BringupError, UsageError)
    assert issubclass(bringup_checks.BringupError, IpbError)


def test_registered_laws_pass():
    from ipb_control.plugin import registered_names

    for name in registered_names():
        bringup_checks.check_law(name)
