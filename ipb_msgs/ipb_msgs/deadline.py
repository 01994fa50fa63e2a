"""A watchdog on the monotonic clock that re-arming does not wake: a Linux ``timerfd``.

A controller answering each JointState needs a watchdog that fires when the
states stop: first 1.5 periods after the newest state, then once a period.
Done with a ROS timer that every state resets, the reset triggers the timer's
guard condition, so the wait set the timer is in wakes once more per state
for nothing.  :class:`Deadline` re-arms a kernel timer instead
(``timerfd_settime``, one system call, no thread woken); its own thread
blocks in ``read`` and runs the callback only when the timer expires.

Only for the steady clock: a node on simulated time keeps the ROS timer
(:class:`ipb_msgs.fast_loop.Watchdog` chooses).
"""
import ctypes
import os
import threading

from .errors import IpbError
from .realtime import make_realtime, name_native_thread

CLOCK_MONOTONIC = 1
TFD_CLOEXEC = 0o2000000


class _Timespec(ctypes.Structure):
    _fields_ = [("tv_sec", ctypes.c_long), ("tv_nsec", ctypes.c_long)]


class _Itimerspec(ctypes.Structure):
    _fields_ = [("it_interval", _Timespec), ("it_value", _Timespec)]


class DeadlineError(IpbError, ValueError):
    """The kernel refused a timerfd call (``errno`` holds its error number)."""

    def __init__(self, errno, message):
        super().__init__(message)
        self.errno = errno


_libc = None


def _c():
    global _libc
    if _libc is None:
        lib = ctypes.CDLL(None, use_errno=True)
        lib.timerfd_create.argtypes = (ctypes.c_int, ctypes.c_int)
        lib.timerfd_settime.argtypes = (ctypes.c_int, ctypes.c_int, ctypes.POINTER(_Itimerspec),
                                        ctypes.c_void_p)
        _libc = lib
    return _libc


def _spec(ns):
    return _Timespec(ns // 1_000_000_000, ns % 1_000_000_000)


def available():
    """True where a timerfd can be created (Linux)."""
    try:
        fd = _c().timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC)
    except (OSError, AttributeError):
        return False
    if fd < 0:
        return False
    os.close(fd)
    return True


class Deadline:
    """``callback()`` once ``first_ns`` after the last :meth:`arm`, then every ``period_ns``.

    Parameters
    ----------
    callback : callable
        Runs in this object's thread (the caller serialises it with its own lock).
    name : str
        Thread name.
    priority : int
        ``SCHED_FIFO`` priority of the thread (0: normal).

    Attributes
    ----------
    fires : int
        Expiries handled (several expiries read at once count as one call).
    """

    def __init__(self, callback, name="ipb-deadline", priority=0):
        self.callback = callback
        self.name = name
        self.priority = priority
        self.fires = 0
        self.error = None
        fd = _c().timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC)
        if fd < 0:
            err = ctypes.get_errno()
            raise DeadlineError(err, f"timerfd_create: {os.strerror(err)}")
        self._fd = fd
        self._stopping = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def arm(self, first_ns, period_ns):
        """Expire ``first_ns`` from now, then every ``period_ns`` (0: once); replaces any pending expiry.

        Does nothing once :meth:`close` began (a late caller racing the shutdown).
        """
        if self._stopping:
            return
        self._settime(max(1, int(first_ns)), period_ns)

    def _settime(self, first_ns, period_ns):
        spec = _Itimerspec(_spec(int(period_ns)), _spec(int(first_ns)))  # it_value 0 disarms
        if _c().timerfd_settime(self._fd, 0, ctypes.byref(spec), None) != 0:
            err = ctypes.get_errno()
            raise DeadlineError(err, f"timerfd_settime: {os.strerror(err)}")

    def disarm(self):
        """No expiry until the next :meth:`arm`."""
        if not self._stopping:
            self._settime(0, 0)

    def _run(self):
        if self.priority:
            make_realtime(self.priority)  # a refusal was already reported by the loop
        name_native_thread(self.name)
        while True:
            try:
                os.read(self._fd, 8)  # blocks (GIL released) until an expiry
            except OSError:
                return  # closed
            if self._stopping:
                return
            self.fires += 1
            try:
                self.callback()
            except Exception as exc:  # noqa: BLE001 - kept for the owner, the thread goes on
                self.error = exc

    def close(self, timeout=2.0):
        """Stop the thread and close the timer; idempotent."""
        if self._stopping:
            return
        self._stopping = True
        self._settime(1, 0)  # wake the reader now
        if self._thread is not threading.current_thread():
            self._thread.join(timeout)
        os.close(self._fd)
