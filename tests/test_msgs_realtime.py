"""ipb_msgs.realtime: SCHED_FIFO for a loop thread, and a clean one-line refusal."""
import os
import threading

import pytest

from ipb_msgs import realtime
from ipb_msgs.realtime import (RealtimeError, apply_to_loop_thread, make_realtime, make_threads_realtime,
                              process_threads)


def _refuse(exc):
    def setscheduler(*_args):
        raise exc
    return setscheduler


def test_zero_changes_nothing(monkeypatch):
    monkeypatch.setattr(os, "sched_setscheduler", _refuse(AssertionError("must not be called")))
    assert make_realtime(0) is None


def test_eperm_is_one_line_saying_what_is_needed(monkeypatch):
    monkeypatch.setattr(os, "sched_setscheduler", _refuse(PermissionError(1, "Operation not permitted")))
    why = make_realtime(10)
    assert "EPERM" in why and "priority 10" in why and "ulimit -r" in why and "\n" not in why


def test_a_gone_thread_and_other_os_errors_are_reported(monkeypatch):
    monkeypatch.setattr(os, "sched_setscheduler", _refuse(ProcessLookupError(3, "No such process")))
    assert "ended" in make_realtime(5, tid=123456)
    monkeypatch.setattr(os, "sched_setscheduler", _refuse(OSError(22, "Invalid argument")))
    assert "Invalid argument" in make_realtime(5)


def test_the_policy_and_priority_asked_for_are_passed(monkeypatch):
    calls = []
    monkeypatch.setattr(os, "sched_setscheduler", lambda tid, policy, param: calls.append(
        (tid, policy, param.sched_priority)))
    assert make_realtime(42, tid=7) is None
    assert calls == [(7, os.SCHED_FIFO, 42)]


def test_threads_count_what_was_granted_and_keep_the_first_refusal(monkeypatch):
    def setscheduler(tid, _policy, _param):
        if tid == 2:
            raise PermissionError(1, "Operation not permitted")
    monkeypatch.setattr(os, "sched_setscheduler", setscheduler)
    made, why = make_threads_realtime(10, [1, 2, 3])
    assert made == 2 and "EPERM" in why


@pytest.mark.parametrize("bad", [-1, 100, 2.5, True, "10"])
def test_a_bad_priority_is_refused(bad):
    with pytest.raises(RealtimeError):
        make_realtime(bad)


def test_no_sched_fifo_on_this_system(monkeypatch):
    monkeypatch.delattr(os, "SCHED_FIFO")
    assert "not available" in make_realtime(10)


def test_process_threads_lists_this_process_threads():
    seen, stop = [], threading.Event()
    worker = threading.Thread(target=lambda: (seen.append(threading.get_native_id()), stop.wait(10)))
    worker.start()
    try:
        while not seen:
            stop.wait(0.01)
        tids = process_threads()
        assert os.getpid() in tids and seen[0] in tids
        assert os.getpid() not in process_threads(exclude=(os.getpid(),))
    finally:
        stop.set()
        worker.join()


class _Logger:
    def __init__(self):
        self.lines = []

    def info(self, text):
        self.lines.append(("info", text))

    def warning(self, text):
        self.lines.append(("warning", text))


def test_a_loop_thread_refused_logs_one_warning_and_runs_normally(monkeypatch):
    monkeypatch.setattr(os, "sched_setscheduler", _refuse(PermissionError(1, "Operation not permitted")))
    log = _Logger()
    assert apply_to_loop_thread(20, "ipb-test-loop", log) is False
    assert len(log.lines) == 1 and log.lines[0][0] == "warning"
    assert log.lines[0][1].startswith("ipb-test-loop: ") and "EPERM" in log.lines[0][1]


def test_a_loop_thread_granted_takes_the_dds_threads_along_and_the_main_thread_just_above_normal(monkeypatch):
    calls = []
    monkeypatch.setattr(os, "sched_setscheduler", lambda tid, policy, param: calls.append((tid, param.sched_priority)))
    main = threading.main_thread().native_id
    monkeypatch.setattr(realtime, "is_realtime", lambda tid=0: tid != main)
    monkeypatch.setattr(realtime, "process_threads", lambda exclude=(): [t for t in (11, 12, 13)
                                                                        if t not in exclude])
    log, out = _Logger(), []
    worker = threading.Thread(target=lambda: out.append(apply_to_loop_thread(10, "ipb-test-loop", log)))
    worker.start()
    worker.join()
    assert out == [True] and calls == [(0, 10), (11, 10), (12, 10), (13, 10), (main, realtime.EXECUTOR_PRIORITY)]
    assert log.lines == [("info", "ipb-test-loop: SCHED_FIFO priority 10 (the loop thread and 3 DDS threads; "
                                  "the executor thread 1)")]


def test_off_logs_nothing(monkeypatch):
    monkeypatch.setattr(os, "sched_setscheduler", _refuse(AssertionError("must not be called")))
    log = _Logger()
    assert apply_to_loop_thread(0, "ipb-test-loop", log) is False and log.lines == []


def test_make_nice_lowers_every_thread_of_the_process_and_refuses_bad_values():
    import subprocess
    import sys

    code = ("import os, threading, time\n"
            "from ipb_msgs.realtime import make_nice, process_threads\n"
            "stop = threading.Event(); t = threading.Thread(target=stop.wait); t.start()\n"
            "n = make_nice(7)\n"
            "later = threading.Thread(target=lambda: print(os.getpriority(os.PRIO_PROCESS, 0))); later.start(); later.join()\n"
            "print(n, sorted({os.getpriority(os.PRIO_PROCESS, tid) for tid in process_threads()}))\n"
            "stop.set()\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[0] == "7"  # a thread started after inherits it
    assert out[1] == "2 [7]"  # the main thread and the one that existed


@pytest.mark.parametrize("bad", [-1, 20, 1.5, True, "5"])
def test_make_nice_refuses_values_outside_0_to_19(bad):
    from ipb_msgs.realtime import RealtimeError, make_nice

    with pytest.raises(RealtimeError):
        make_nice(bad)


def test_a_main_thread_already_real_time_is_left_at_its_priority(monkeypatch):
    calls = []
    monkeypatch.setattr(os, "sched_setscheduler", lambda tid, policy, param: calls.append(tid))
    monkeypatch.setattr(realtime, "is_realtime", lambda tid=0: True)
    monkeypatch.setattr(realtime, "process_threads", lambda exclude=(): [])
    worker = threading.Thread(target=lambda: apply_to_loop_thread(10, "ipb-test-loop", _Logger()))
    worker.start()
    worker.join()
    assert calls == [0]  # the loop thread only: a benchmark's real-time publisher keeps its priority
