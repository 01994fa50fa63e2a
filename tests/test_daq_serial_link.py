"""SerialLink over a pseudo-terminal: data, writes, loss and reconnection."""
import threading
import time

import pytest

from ipb_sim.daq_emulator_main import PtyEndpoint
from ipb_daq.serial_link import LinkError, SerialLink


def wait_for(cond, timeout=5.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(0.01)
    return False


def test_reads_writes_and_reconnects_after_the_port_vanishes(tmp_path):
    link_path = str(tmp_path / "daq")
    ep = PtyEndpoint(link_path)
    got, logs, connects = [], [], []
    lock = threading.Lock()

    def on_data(data, t):
        with lock:
            got.append(data)

    link = SerialLink(link_path, 1_000_000, on_data, time.monotonic, logs.append,
                      on_connect=lambda: connects.append(1), reconnect_period=0.1)
    link.start()
    try:
        assert link.connected.wait(5.0)
        ep.write(b"hello\x00")
        assert wait_for(lambda: b"".join(got) == b"hello\x00")
        assert link.write(b"cmd\x00")
        received = bytearray()
        assert wait_for(lambda: received.extend(ep.read()) or bytes(received) == b"cmd\x00")
        ep.close()                                   # unplugged
        assert wait_for(lambda: link.lost_count == 1 and not link.connected.is_set())
        assert link.write(b"x") is False
        ep2 = PtyEndpoint(link_path)                 # plugged in again (new pty, same link)
        try:
            assert wait_for(lambda: len(connects) == 2)
            ep2.write(b"again\x00")
            assert wait_for(lambda: b"again\x00" in b"".join(got))
        finally:
            ep2.close()
    finally:
        link.stop()
    text = "\n".join(logs)
    assert "lost" in text and text.count("DAQ connected") == 2


def test_missing_port_is_retried_and_logged_once(tmp_path):
    logs = []
    link = SerialLink(str(tmp_path / "nothing"), 115200, lambda d, t: None, time.monotonic,
                      logs.append, reconnect_period=0.05)
    link.start()
    time.sleep(0.3)
    link.stop()
    assert len([m for m in logs if "not available" in m]) == 1


def test_bad_parameters():
    with pytest.raises(LinkError):
        SerialLink("", 9600, None, None, None)


def test_the_reader_runs_real_time_when_asked_or_says_why_not(tmp_path):
    """A firmware that keeps its rate fills the port's buffer when its reader is starved."""
    from ipb_msgs import realtime

    link_path = str(tmp_path / "daq")
    ep = PtyEndpoint(link_path)
    seen, logs = [], []
    link = SerialLink(link_path, 1_000_000, lambda d, t: seen.append(realtime.is_realtime()), time.monotonic,
                      logs.append, realtime_priority=1)
    link.start()
    try:
        assert link.connected.wait(5.0)
        ep.write(b"x\x00")
        assert wait_for(lambda: seen)
    finally:
        link.stop()
        ep.close()
    refused = [m for m in logs if "SCHED_FIFO" in m]
    assert seen[0] is not bool(refused)  # real-time, or one line saying why it is not


def test_a_bad_realtime_priority_is_refused_at_construction():
    from ipb_msgs.realtime import RealtimeError

    with pytest.raises(RealtimeError):
        SerialLink("/dev/null", 9600, None, None, None, realtime_priority=100)
