"""ipb_msgs.deadline: a timerfd watchdog that re-arming does not wake."""
import threading
import time

import pytest

from ipb_msgs import deadline
from ipb_msgs.deadline import Deadline

pytestmark = pytest.mark.skipif(not deadline.available(), reason="needs Linux timerfd")


def _wait(predicate, timeout=20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not predicate():
        time.sleep(0.005)
    return predicate()


def test_unarmed_never_fires_and_armed_fires_first_then_each_period():
    calls = []
    d = Deadline(lambda: calls.append(threading.current_thread().name), name="ipb-test-dl")
    try:
        time.sleep(0.05)
        assert calls == []  # created disarmed
        d.arm(1_000_000, 1_000_000)
        assert _wait(lambda: len(calls) >= 3)
    finally:
        d.close()
    assert set(calls) == {"ipb-test-dl"} and d.fires == len(calls)


def test_rearming_replaces_the_pending_expiry():
    calls = []
    d = Deadline(lambda: calls.append(1))
    try:
        d.arm(60_000_000_000, 0)  # a minute away
        for _ in range(50):  # each re-arm pushes it out again; none of them wakes the thread
            d.arm(60_000_000_000, 0)
        time.sleep(0.05)
        assert calls == []
        d.arm(1, 0)  # one-shot, now
        assert _wait(lambda: calls == [1])
        time.sleep(0.05)
        assert calls == [1]  # period 0: once
    finally:
        d.close()


def test_disarm_close_and_late_arm():
    calls = []
    d = Deadline(lambda: calls.append(1))
    d.arm(60_000_000_000, 1_000_000)
    d.disarm()
    d.close()
    d.close()  # idempotent
    assert not d._thread.is_alive() and calls == []
    d.arm(1, 0)  # after close: ignored (a feeder racing the shutdown)
    d.disarm()


def test_callback_error_is_kept_and_the_thread_goes_on():
    calls = []

    def flaky():
        calls.append(1)
        if len(calls) == 1:
            raise ValueError("first tick fails")

    d = Deadline(flaky)
    try:
        d.arm(1_000_000, 1_000_000)
        assert _wait(lambda: len(calls) >= 3)
    finally:
        d.close()
    assert isinstance(d.error, ValueError)
