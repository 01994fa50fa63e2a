"""ipb_msgs.lifeline: a child goes when its launcher goes, and stops once on SIGINT/SIGTERM.

Each test runs a small launcher and child in subprocesses (the child uses
:class:`Stopper` as ``ipb_msgs.node_main`` does) and reads what the child
printed.  Waits are polls with a generous bound, not timing assertions.
"""
import os
import signal
import subprocess
import sys
import threading
import time

import pytest

from ipb_msgs import lifeline

CHILD = """
import sys, threading, time
from ipb_msgs.lifeline import Stopper, ENV_FD
hang, done = sys.argv[1] == "hang", threading.Event()
def on_stop(reason):
    print("stop:", reason, flush=True)
    while hang:
        time.sleep(1)
    done.set()
s = Stopper(on_stop).install()
print("ready", ENV_FD in __import__("os").environ, flush=True)
while not done.is_set():
    time.sleep(0.01)
s.finished(0)
print("finished", flush=True)
"""

LAUNCHER = """
import os, subprocess, sys, time
from ipb_msgs.lifeline import Lifeline
line = Lifeline()
child = subprocess.Popen([sys.executable, "-c", sys.argv[1], sys.argv[2]], env=dict(os.environ, **line.env()),
                         pass_fds=line.fds, stdout=open(sys.argv[3], "w"), start_new_session=True)
line.children_started([child.pid] if sys.argv[2] == "deaf" else [])
print(child.pid, flush=True)
if sys.argv[2] == "deaf":
    sys.stdin.readline()  # the test says when to close the lifeline normally
    line.close()
    print("closed", flush=True)
time.sleep(600)
"""
#: a node that never watches its lifeline (stuck): only the reaper ends it
DEAF = """
import signal, time
signal.signal(signal.SIGINT, signal.SIG_IGN)
signal.signal(signal.SIGTERM, signal.SIG_IGN)
print("ready", flush=True)
time.sleep(600)
"""


def _poll(predicate, bound=20.0):
    end = time.monotonic() + bound
    while time.monotonic() < end and not predicate():
        time.sleep(0.01)
    return predicate()


def _gone(pid):
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] == "Z"
    except FileNotFoundError:
        return True


class Pair:
    def __init__(self, tmp_path, mode="normal"):
        self.out = tmp_path / "child.txt"
        self.launcher = subprocess.Popen([sys.executable, "-c", LAUNCHER, DEAF if mode == "deaf" else CHILD, mode,
                                          str(self.out)], stdout=subprocess.PIPE, stdin=subprocess.PIPE, text=True)
        self.child = int(self.launcher.stdout.readline())
        assert _poll(lambda: "ready" in self.text()), self.text()

    def text(self):
        return self.out.read_text() if self.out.exists() else ""

    def close(self):
        for pid in (self.child, self.launcher.pid):
            if not _gone(pid):
                os.kill(pid, signal.SIGKILL)
        self.launcher.wait(10)


@pytest.fixture
def pair(tmp_path, request):
    p = Pair(tmp_path, getattr(request, "param", "normal"))
    yield p
    p.close()


def test_the_lifeline_leaves_no_trace_in_the_childs_environment(pair):
    assert "ready False" in pair.text()  # grandchildren do not watch an fd that is not theirs


def test_sigkill_of_the_launcher_stops_the_child(pair):
    os.kill(pair.launcher.pid, signal.SIGKILL)
    assert _poll(lambda: _gone(pair.child))
    assert pair.text().splitlines()[1:] == [f"stop: {lifeline.LAUNCHER_DIED}"]  # finished() exits at once


def test_sigterm_stops_once_and_the_launcher_lives_on(pair):
    os.kill(pair.child, signal.SIGTERM)
    os.kill(pair.child, signal.SIGTERM)
    assert _poll(lambda: _gone(pair.child))
    assert pair.text().splitlines()[1:] == ["stop: SIGTERM", "finished"]
    assert pair.launcher.poll() is None


def _delivered(pid, sig):
    """Whether ``sig`` is no longer pending for ``pid`` (its handler ran)."""
    with open(f"/proc/{pid}/status") as f:
        masks = {k: int(v, 16) for k, v in (line.split(":\t") for line in f if line.startswith(("SigPnd", "ShdPnd")))}
    return not any(m & (1 << (int(sig) - 1)) for m in masks.values())


def test_the_death_signal_from_a_living_launcher_is_ignored(pair):
    """PDEATHSIG fires when the forking *thread* ends: with the launcher alive it is no stop."""
    os.kill(pair.child, lifeline.DEATH_SIGNAL)
    assert _poll(lambda: _delivered(pair.child, lifeline.DEATH_SIGNAL))
    os.kill(pair.child, signal.SIGINT)
    assert _poll(lambda: _gone(pair.child))
    assert pair.text().splitlines()[1:] == ["stop: SIGINT", "finished"]


@pytest.mark.parametrize("pair", ["hang"], indirect=True)
def test_a_second_request_ends_a_stuck_stop_within_the_budget(pair):
    os.kill(pair.child, signal.SIGINT)
    assert _poll(lambda: "stop: SIGINT" in pair.text())
    os.kill(pair.child, signal.SIGTERM)  # the stop hangs: the kernel timer ends the process
    assert _poll(lambda: _gone(pair.child))
    assert "finished" not in pair.text()


@pytest.mark.parametrize("pair", ["hang"], indirect=True)
def test_the_launchers_death_ends_a_stuck_stop(pair):
    os.kill(pair.child, signal.SIGINT)
    assert _poll(lambda: "stop: SIGINT" in pair.text())
    os.kill(pair.launcher.pid, signal.SIGKILL)
    assert _poll(lambda: _gone(pair.child))


def test_pdeathsig_is_asked_for_only_from_the_main_thread():
    line = lifeline.Lifeline()
    try:
        assert line.env()[lifeline.ENV_PDEATHSIG] == "1"
        seen = []
        t = threading.Thread(target=lambda: seen.append(line.env()[lifeline.ENV_PDEATHSIG]))
        t.start()
        t.join()
        assert seen == ["0"]
        assert line.env()[lifeline.ENV_PARENT] == str(os.getpid())
    finally:
        line.close()


def test_an_inherited_environment_without_the_fd_is_no_lifeline():
    env = {lifeline.ENV_FD: "987", lifeline.ENV_PARENT: "1", lifeline.ENV_PDEATHSIG: "1"}
    assert lifeline._take_lifeline(env) == (None, None, False)
    assert env == {}


def test_closing_the_lifeline_twice_is_harmless():
    line = lifeline.Lifeline()
    line.children_started()
    line.close()
    line.close()
    assert line.read_fd is None and line.write_fd is None


@pytest.mark.parametrize("pair", ["deaf"], indirect=True)
def test_the_reaper_kills_a_node_that_cannot_stop_itself(pair):
    os.kill(pair.launcher.pid, signal.SIGKILL)
    assert _poll(lambda: _gone(pair.child))


@pytest.mark.parametrize("pair", ["deaf"], indirect=True)
def test_a_normal_close_stops_the_reaper_first(pair):
    pair.launcher.stdin.write("\n")
    pair.launcher.stdin.flush()
    assert pair.launcher.stdout.readline().strip() == "closed"
    time.sleep(2 * lifeline.REAP_AFTER_S)  # what the reaper would have waited before killing
    assert not _gone(pair.child)


def test_start_time_tells_processes_apart():
    me = lifeline.start_time(os.getpid())
    assert me == lifeline.start_time(os.getpid()) and me >= 0
    other = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(5)"])
    try:
        assert lifeline.start_time(other.pid) >= me
    finally:
        other.kill()
        other.wait()


HURRIED = """
import sys, threading, time
from ipb_msgs import lifeline
lifeline.DEATH_BUDGET_S = 60.0  # the kernel timer stays out of it: the exit code is finished()'s
done = threading.Event()
def on_stop(reason):
    print("stop:", reason, flush=True)
    while not s.hurried:  # a slow stop (a bag being closed) that a second request overtakes
        time.sleep(0.01)
    done.set()
s = lifeline.Stopper(on_stop).install()
print("ready", flush=True)
done.wait(60)
s.finished(3)
sys.exit(0)
"""


def _hurried_exit_code(script, ready, tmp_path):
    """Run ``script`` until it prints ``ready``, send SIGINT then SIGTERM; its exit code."""
    out = tmp_path / "child.txt"
    child = subprocess.Popen([sys.executable, "-c", script], stdout=open(out, "w"))
    try:
        assert _poll(lambda: ready in out.read_text())
        child.send_signal(signal.SIGINT)
        assert _poll(lambda: "stop: SIGINT" in out.read_text())
        child.send_signal(signal.SIGTERM)
        return child.wait(60)
    finally:
        child.kill()
        child.wait(10)


def test_a_node_that_finished_while_hurried_exits_with_its_own_code(tmp_path):
    """Its files are closed: it ends at once with its code, not later by the forced exit's SIGALRM."""
    assert _hurried_exit_code(HURRIED, "ready", tmp_path) == 3


LINGERING = """
import sys
from ipb_msgs import lifeline
lifeline.DEATH_BUDGET_S = 60.0  # the kernel timer stays out of it: the exit code is linger()'s
s = lifeline.Stopper(lambda reason: print("stop:", reason, flush=True)).install()
print("ready", flush=True)
s.finished(4)  # not hurried: returns
print("lingering", flush=True)
s.linger(60.0, 4)
sys.exit(0)
"""


def test_a_second_request_ends_a_linger_with_the_nodes_own_code(tmp_path):
    """A source keeping its writers after close() ends at once when the stop is hurried."""
    assert _hurried_exit_code(LINGERING, "lingering", tmp_path) == 4


def test_an_unhurried_linger_returns_after_its_time():
    s = lifeline.Stopper(lambda reason: None)
    t0 = time.monotonic()
    s.linger(0.05, 4)
    assert time.monotonic() - t0 >= 0.05
