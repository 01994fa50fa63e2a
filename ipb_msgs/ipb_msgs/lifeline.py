"""A node process's tie to the launcher that started it, and its one stop path.

Two halves, no rclpy here (see :mod:`ipb_msgs.node_main` for the node's use):

* :class:`Lifeline`, in the launcher (:class:`ipb_bringup.graph.Graph`): one pipe
  whose write end only the launcher holds.  Each child gets the read end
  (``IPB_LIFELINE_FD``) and the launcher's pid (``IPB_LIFELINE_PARENT``).
  When the launcher dies, by any cause (SIGKILL included), the kernel closes
  its end and every child's read returns EOF at once.
* :class:`Stopper`, in the child: one thread that turns SIGINT, SIGTERM and
  the launcher's death into a single call of ``on_stop(reason)``, outside the
  signal handler (so a node can still publish its last 0 V and brake the
  motor: the ROS context is still up then), and, when the launcher died or a
  second request came, ends the process after :data:`DEATH_BUDGET_S` whatever
  the node is doing.

* the reaper (:func:`reap`), a small process the launcher starts beside the
  nodes: it watches the same pipe and SIGKILLs, :data:`REAP_AFTER_S` after
  the launcher's death, every node still there.  A node's own stop needs the
  GIL; a node stuck holding it (a garbage collection of a big heap under CPU
  load took over 1 s) would otherwise outlive the launcher.

A second, independent path into the child: it also asks the kernel for a
parent-death signal (``prctl(PR_SET_PDEATHSIG)``, Linux).  The kernel sends it
when the *thread* that forked the child exits, not the process, so the
launcher asks for it only when it forks from its main thread
(``IPB_LIFELINE_PDEATHSIG=1``), and the child still checks ``getppid()``
before it believes the signal.  The signal is :data:`DEATH_SIGNAL`, one no
one else sends, so it is never mistaken for a stop request.
"""
import ctypes
import os
import select
import signal
import subprocess
import sys
import threading
import time

ENV_FD = "IPB_LIFELINE_FD"
ENV_PARENT = "IPB_LIFELINE_PARENT"
ENV_PDEATHSIG = "IPB_LIFELINE_PDEATHSIG"
#: The parent-death signal (a real-time signal: nothing else sends it).
DEATH_SIGNAL = signal.SIGRTMIN + 2
#: After the launcher's death (or a second stop request) the process is gone within this [s].
DEATH_BUDGET_S = 0.3
#: ...and the reaper kills what is still there this long after the launcher's death [s].
REAP_AFTER_S = 0.4
PR_SET_PDEATHSIG = 1  # <linux/prctl.h>
LAUNCHER_DIED = "the launcher died"


class Lifeline:
    """The launcher's end: ``env()`` and ``fds`` for each child, ``close()`` when all are gone."""

    def __init__(self):
        self.read_fd, self.write_fd = os.pipe()  # both close-on-exec: only pass_fds hands one on
        self.reaper = None

    @property
    def fds(self):
        """What ``subprocess.Popen(pass_fds=...)`` gives each child."""
        return (self.read_fd,)

    def env(self):
        """Environment entries telling a child to watch this lifeline."""
        main = threading.current_thread() is threading.main_thread()
        return {ENV_FD: str(self.read_fd), ENV_PARENT: str(os.getpid()), ENV_PDEATHSIG: "1" if main else "0"}

    def children_started(self, pids=()):
        """Every child holds a read end: start the reaper of ``pids``, then drop the launcher's read end.

        The reaper (:func:`reap`, a small process of its own) also watches the
        lifeline, and SIGKILLs what is left of ``pids`` :data:`REAP_AFTER_S`
        after the launcher's death: a node whose interpreter is stuck holding
        the GIL (a long garbage collection, a native call) cannot run its own
        stop, and the kernel timer is armed only by that stop.
        """
        if pids:
            targets = [f"{pid}:{start_time(pid)}" for pid in pids]
            self.reaper = subprocess.Popen([sys.executable, "-m", "ipb_msgs.lifeline", str(self.read_fd), *targets],
                                           pass_fds=self.fds, start_new_session=True, stdin=subprocess.DEVNULL)
        self._close("read_fd")

    def stop_reaper(self):
        """A normal stop: the reaper must not outlive the graph (nor kill a reused pid later)."""
        if self.reaper is not None and self.reaper.poll() is None:
            self.reaper.kill()
            self.reaper.wait()

    def close(self):
        self.stop_reaper()
        self._close("read_fd")
        self._close("write_fd")

    def _close(self, name):
        fd = getattr(self, name)
        if fd is not None:
            setattr(self, name, None)
            os.close(fd)


def set_parent_death_signal(sig):
    """``prctl(PR_SET_PDEATHSIG, sig)``; False where there is no such call (not Linux)."""
    if not sys.platform.startswith("linux"):
        return False
    libc = ctypes.CDLL(None, use_errno=True)
    return libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0


def _take_lifeline(environ):
    """``(fd, parent pid, pdeathsig wanted)`` from ``environ`` (removed: not for grandchildren)."""
    fd, parent = environ.pop(ENV_FD, None), environ.pop(ENV_PARENT, None)
    wanted = environ.pop(ENV_PDEATHSIG, "0") == "1"
    if fd is None or parent is None:
        return None, None, False
    try:
        fd, parent = int(fd), int(parent)
        os.fstat(fd)
    except (ValueError, OSError):  # not really ours (an inherited environment): no lifeline
        return None, None, False
    return fd, parent, wanted


class Stopper:
    """Calls ``on_stop(reason)`` once, from its own thread, on SIGINT, SIGTERM or the launcher's death.

    Parameters
    ----------
    on_stop : callable(str)
        The node's stop: runs while the process is otherwise untouched (no
        exception raised into the main thread).
    environ : mapping, optional
        Where the lifeline is described (``os.environ``).

    ``install()`` must run in the main thread (signal handlers).  ``reason``
    is ``"SIGINT"``, ``"SIGTERM"`` or :data:`LAUNCHER_DIED`; ``launcher_died``
    says whether the launcher is gone; ``hurried`` whether a second request
    came.  :meth:`finished` ends the process at once in either case: the
    launcher is gone (nothing left to report to), or it is escalating and the
    kernel timer would otherwise end a node whose files are already closed
    by signal, a failure to the launcher.
    """

    def __init__(self, on_stop, environ=None):
        self.on_stop = on_stop
        self.environ = os.environ if environ is None else environ
        self.reason = None
        self.launcher_died = False
        self.hurried = False
        self._hurry = threading.Event()  # set with hurried: ends a linger
        self.parent = None
        self._wake_r = self._wake_w = self._lifeline = None
        self._thread = None

    def install(self):
        self._wake_r, self._wake_w = os.pipe()
        os.set_blocking(self._wake_w, False)
        for sig in (signal.SIGINT, signal.SIGTERM, DEATH_SIGNAL):
            signal.signal(sig, _ignore)  # the byte on the wake-up pipe is what counts
        signal.signal(signal.SIGALRM, signal.SIG_DFL)  # the deadline of a forced exit
        signal.set_wakeup_fd(self._wake_w, warn_on_full_buffer=False)
        self._lifeline, self.parent, pdeathsig = _take_lifeline(self.environ)
        if pdeathsig:
            set_parent_death_signal(DEATH_SIGNAL)
        self._thread = threading.Thread(target=self._watch, name="ipb-stopper", daemon=True)
        self._thread.start()
        return self

    def _launcher_gone(self):
        return self.parent is not None and os.getppid() != self.parent

    def _watch(self):
        watched = [self._wake_r] + ([self._lifeline] if self._lifeline is not None else [])
        if self._launcher_gone():  # died before prctl: no signal will come
            self._request(LAUNCHER_DIED)
        while True:
            ready, _, _ = select.select(watched, [], [])
            if self._lifeline in ready and not os.read(self._lifeline, 64):
                watched.remove(self._lifeline)  # EOF: the launcher's end is closed
                self._request(LAUNCHER_DIED)
            if self._wake_r in ready:
                for signum in os.read(self._wake_r, 64):
                    if signum == DEATH_SIGNAL:
                        if self._launcher_gone():  # else the forking thread ended, not the launcher
                            self._request(LAUNCHER_DIED)
                    elif signum in (signal.SIGINT, signal.SIGTERM):
                        self._request(signal.Signals(signum).name)

    def _request(self, reason):
        died = reason == LAUNCHER_DIED
        if self.reason is not None:  # already stopping: a second request or the launcher's death
            if not self.launcher_died and (died or reason != self.reason):
                self.launcher_died = self.launcher_died or died
                self.hurried = True
                self._hurry.set()
                self._force_exit_later()
            return
        self.reason, self.launcher_died = reason, died
        if died:
            self._force_exit_later()
        # in a thread of its own, so that the watcher still sees a second request or the death
        threading.Thread(target=self._call_on_stop, args=(reason,), name="ipb-stop", daemon=True).start()

    def _call_on_stop(self, reason):
        try:
            self.on_stop(reason)
        except Exception as exc:  # noqa: BLE001 - the stop must go on
            print(f"stop: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)

    @staticmethod
    def _force_exit_later():
        # A kernel timer, not a Python thread: a thread needs the GIL, which a native call
        # blocked in DDS teardown can hold for seconds.  SIGALRM's default action ends the process.
        signal.setitimer(signal.ITIMER_REAL, DEATH_BUDGET_S)

    def finished(self, code=0):
        """The node is done (files closed): with the launcher gone or hurrying, exit now with ``code``.

        Skipping DDS teardown then is what the forced exit would do anyway,
        but with the node's own exit code rather than death by SIGALRM.
        """
        if self.launcher_died or self.hurried:
            _exit_now(code)

    def linger(self, seconds, code=0):
        """Wait ``seconds`` after :meth:`finished` (a data source keeping its writers for a
        recorder that is behind); a second request or the launcher's death meanwhile exits at
        once with ``code``, not later by the forced exit's SIGALRM."""
        if seconds > 0 and self._hurry.wait(seconds):
            _exit_now(code)


def _ignore(signum, frame):
    """The Python-level handler: nothing (the wake-up byte is handled in the stopper thread)."""


def _exit_now(code):
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001 - a closed or removed log: exit anyway
            pass
    os._exit(code)


def start_time(pid):
    """The kernel's start time of ``pid`` (clock ticks since boot): tells a reused pid apart."""
    with open(f"/proc/{pid}/stat") as f:
        return int(f.read().rsplit(")", 1)[1].split()[19])


def reap(fd, targets, after_s=None):
    """Block until the lifeline ``fd`` closes, wait ``after_s``, SIGKILL the ``(pid, start time)`` left."""
    while os.read(fd, 64):
        pass
    time.sleep(REAP_AFTER_S if after_s is None else after_s)
    for pid, started in targets:
        try:
            if start_time(pid) == started:
                os.killpg(pid, signal.SIGKILL)  # each node leads its own process group
        except (OSError, ValueError, IndexError):
            pass  # gone already


if __name__ == "__main__":  # the reaper: python -m ipb_msgs.lifeline FD PID:START ...
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # only the lifeline ends it (or the launcher's SIGKILL)
    reap(int(sys.argv[1]), [tuple(int(v) for v in t.split(":")) for t in sys.argv[2:]])
