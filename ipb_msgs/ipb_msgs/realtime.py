"""Real-time (``SCHED_FIFO``) scheduling for a node's hot threads, refused cleanly.

A bench PC runs its control loop thread under the POSIX real-time policy
``SCHED_FIFO``: such a thread runs whenever it is ready, ahead of every
normal (``SCHED_OTHER``) thread, so a compiler, a browser or
``stress-ng --cpu 2`` beside it cannot delay it (ros2_control's
``realtime_tools`` does the same for its controller manager thread).  The
kernel's RT throttling (``/proc/sys/kernel/sched_rt_runtime_us``, 95 % of
each second by default) keeps a runaway real-time thread from locking the
machine; the loops this is applied to always block in a wait
(:mod:`ipb_msgs.fast_loop`), they never spin.

Setting it needs ``CAP_SYS_NICE`` (root) or an ``RLIMIT_RTPRIO`` of at
least the priority (``ulimit -r``; ``@realtime - rtprio 98`` in
``/etc/security/limits.conf``).  Without it the OS answers ``EPERM``;
:func:`make_realtime` then returns the reason as one line and the thread
runs on as before.

On Linux a thread is a task with its own id, so :func:`make_realtime`
with ``tid=0`` changes only the calling thread, and :func:`process_threads`
lists the others (the DDS library's receive threads, which wake the loop:
a real-time loop whose DDS receive thread waits behind ``stress-ng`` for
its turn is not real-time).
"""
import os

from .errors import IpbError

#: Highest ``SCHED_FIFO`` priority Linux accepts.
MAX_PRIORITY = 99
#: ``SCHED_FIFO`` priority of a real-time node's executor (main) thread: above normal threads only.
EXECUTOR_PRIORITY = 1


class RealtimeError(IpbError, ValueError):
    """A priority outside 0..99 (0 means: leave the scheduling alone)."""


def check_priority(priority):
    """``priority`` as an int in 0..:data:`MAX_PRIORITY`, else :class:`RealtimeError`."""
    if isinstance(priority, bool) or not isinstance(priority, int):
        raise RealtimeError(f"realtime priority must be an integer 0..{MAX_PRIORITY}, got {priority!r}")
    if not 0 <= priority <= MAX_PRIORITY:
        raise RealtimeError(f"realtime priority must be 0 (off) .. {MAX_PRIORITY}, got {priority}")
    return priority


def make_realtime(priority, tid=0):
    """Put thread ``tid`` (0: the calling thread) under ``SCHED_FIFO`` at ``priority``.

    Parameters
    ----------
    priority : int
        1..99 (higher runs first); 0 changes nothing.
    tid : int
        A Linux thread id (``threading.get_native_id()``) or 0 for the caller.

    Returns
    -------
    str or None
        None when the policy was set (or ``priority`` is 0); otherwise one line
        saying why not (``EPERM``: no ``CAP_SYS_NICE`` / ``RLIMIT_RTPRIO``; a
        system without ``SCHED_FIFO``; the thread already gone).

    Raises
    ------
    RealtimeError
        ``priority`` is not an integer in 0..99.
    """
    if check_priority(priority) == 0:
        return None
    if not hasattr(os, "sched_setscheduler") or not hasattr(os, "SCHED_FIFO"):
        return "SCHED_FIFO is not available on this system"
    try:
        os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except PermissionError:
        return (f"SCHED_FIFO priority {priority} refused (EPERM): needs root/CAP_SYS_NICE or "
                f"'ulimit -r' >= {priority}; running at normal priority")
    except ProcessLookupError:
        return f"thread {tid} ended before it could be made real-time"
    except OSError as exc:
        return f"SCHED_FIFO priority {priority} refused: {exc.strerror or exc}"
    return None


def is_realtime(tid=0):
    """True when thread ``tid`` (0: the caller) runs under ``SCHED_FIFO``."""
    try:
        return os.sched_getscheduler(tid) == os.SCHED_FIFO
    except (AttributeError, OSError):
        return False


def process_threads(exclude=()):
    """Linux thread ids of this process (from ``/proc/self/task``), without ``exclude``."""
    try:
        tids = sorted(int(t) for t in os.listdir("/proc/self/task"))
    except OSError:
        return []
    return [t for t in tids if t not in set(exclude)]


def make_threads_realtime(priority, tids):
    """:func:`make_realtime` on each of ``tids``; returns ``(made, first refusal or None)``."""
    made, refusal = 0, None
    for tid in tids:
        why = make_realtime(priority, tid)
        if why is None:
            made += 1
        elif refusal is None:
            refusal = why
    return made, refusal


def apply_to_loop_thread(priority, name, logger, dds_threads=True):
    """Make the calling loop thread (and the process's other threads but the main one) real-time.

    Called first thing in a wait-set loop's thread (:mod:`ipb_msgs.fast_loop`).
    The other threads that exist by then are the DDS library's (its shared
    memory and UDP receive threads, its event thread): they deliver the
    loop's messages and send its replies, so they get the same priority.
    The main thread, which runs the executor (parameters, services, 1 Hz
    diagnostics), gets :data:`EXECUTOR_PRIORITY` (1): below the loop, so it
    never delays it by running, but above every normal thread, so a browser
    or a compiler cannot preempt it while it holds the GIL or the loop's lock
    (a parameter set from the lab panel under load stalled the real-time loop
    for up to 274 ms before, docs/results.md "Lab panel (issue 25)").

    Parameters
    ----------
    priority : int
        0: nothing happens; 1..99: ``SCHED_FIFO`` priority.
    name : str
        The loop's name, for the log line.
    logger
        Anything with ``info(str)`` and ``warning(str)`` (a node's logger).
    dds_threads : bool
        Also the process's other threads (default True).

    Returns
    -------
    bool
        True when the loop thread runs under ``SCHED_FIFO``; on a refusal one
        warning says why and the loop runs at normal priority.
    """
    if check_priority(priority) == 0:
        return False
    why = make_realtime(priority)
    others = 0
    if why is None and dds_threads:
        import threading

        main = threading.main_thread().native_id
        others, why = make_threads_realtime(priority, process_threads(
            exclude=(threading.get_native_id(), main)))
        if (why is None and main != threading.get_native_id() and priority > EXECUTOR_PRIORITY
                and not is_realtime(main)):  # never lowers a main thread made real-time on purpose
            why = make_realtime(EXECUTOR_PRIORITY, main)
    if why is None:
        logger.info(f"{name}: SCHED_FIFO priority {priority} (the loop thread and {others} DDS threads; "
                    f"the executor thread {EXECUTOR_PRIORITY})")
        return True
    logger.warning(f"{name}: {why}")
    return is_realtime()


def name_native_thread(name):
    """Give the calling thread ``name`` (first 15 bytes) in ``top -H``/``/proc``; best effort."""
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(15, name.encode()[:15] + b"\0", 0, 0, 0)  # PR_SET_NAME
    except (OSError, AttributeError):
        pass


#: The ``realtime_priority`` node parameter's description (controller, bridge, plant).
PARAMETER_DESCRIPTION = ("SCHED_FIFO priority 1-99 of the node's wait-set loop thread and its DDS threads "
                         "(0: normal scheduling; needs root/CAP_SYS_NICE or ulimit -r, else one warning)")


def make_nice(nice):
    """Every thread of this process at CFS niceness ``nice`` (0..19: higher yields the CPU sooner).

    For a node that only watches (the viewer): on a machine shared with a
    control loop, its threads then give way to the loop's normal-priority
    threads (a real-time loop does not need it).  Linux keeps a niceness per
    thread, so each existing thread is set and the threads started later
    inherit it from their creator.  Raising niceness needs no privilege.

    Returns
    -------
    int
        How many threads were set.

    Raises
    ------
    RealtimeError
        ``nice`` is not an integer in 0..19.
    """
    if isinstance(nice, bool) or not isinstance(nice, int) or not 0 <= nice <= 19:
        raise RealtimeError(f"nice must be an integer 0..19, got {nice!r}")
    done = 0
    for tid in process_threads() or [0]:
        try:
            os.setpriority(os.PRIO_PROCESS, tid, max(nice, os.getpriority(os.PRIO_PROCESS, tid)))
            done += 1
        except OSError:  # the thread ended meanwhile
            pass
    return done
