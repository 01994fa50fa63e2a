"""A node's hot path served by its own wait-set loop, outside the rclpy executor.

Every iteration of rclpy's ``SingleThreadedExecutor`` collects all of a
node's entities (the subscriptions, the six parameter services, timers,
guard conditions), enters each handle, builds a new wait set, waits, then
wraps each ready callback in a coroutine.  For a node answering 1000
JointStates a second that bookkeeping, plus building a Python message
object per sample, was most of a core (issue 11: 99 % of a core at 1 kHz).

:class:`FastLoop` serves only what must be fast: a few subscriptions taken
*raw* (the callback gets the CDR bytes, see :mod:`ipb_msgs.cdr`) and ROS
timers (so a ``use_sim_time`` timer still follows ``/clock``), with one
wait set that is built once and refilled, in one thread.  The entities are
created in a callback group the executor never runs, so the normal
executor (``rclpy.spin`` in :mod:`ipb_msgs.node_main`) keeps serving
parameters, services, latched topics and slow timers.  Callbacks of both
run under :attr:`FastLoop.lock`, so node code needs no other locking.

A subscription made with ``direct=True`` is not in the wait set at all: its
callback runs in the DDS library's receive thread, called by rcl's "on new
message" callback (:mod:`ipb_msgs.rcl_callbacks`), so a message costs one
thread wake-up instead of two.  :meth:`FastLoop.watchdog` gives a timer that
each message re-arms without waking anything (:class:`Watchdog`: a kernel
timerfd, :mod:`ipb_msgs.deadline`; a ROS timer on simulated time).

The loop stops on :meth:`stop` (the node's ``close``) or when the context
shuts down (SIGINT): a publish that fails because the context just went
away ends the loop quietly instead of raising ``RCLError: publisher's
context is invalid``.

Both fast paths use rclpy/rcl internals (``_rclpy.WaitSet``, rcl's C callback),
checked by :mod:`ipb_msgs.private_api` against the tested versions.  Where the
wait set may not be used, the loop serves everything by the public executor
path instead: its subscriptions and timers are ordinary rclpy entities (raw
subscriptions, callbacks under :attr:`FastLoop.lock`) that the node's
executor runs.  Where only the callback may not be used, where rcl answers
that the rmw does not support it, or where a message waits
:data:`DIRECT_TIMEOUT_S` without the callback ever having fired (an rmw that
accepts the callback and never calls it), a direct subscription is served by
the loop's wait set, the path every node at normal priority uses.  Each
fallback is logged once and reported as a WARN status ``<node>: fast path``
on ``/diagnostics`` every second.
"""
import sys
import threading
import time

from rclpy.callback_groups import CallbackGroup
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.guard_condition import GuardCondition

from . import private_api
from .diagnostics import WARN, DiagnosticsPublisher
from .errors import IpbError
from .rcl_callbacks import CallbackError, on_new_message
from .watchdog import Watchdog

try:  # a private module of rclpy: private_api.waitset_problem() says whether it may be used
    from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
except ImportError:  # pragma: no cover - an rclpy without it: the executor path
    _rclpy = None
from .realtime import apply_to_loop_thread, check_priority, name_native_thread

#: Longest single wait [s]: the loop checks for shutdown at least this often.
MAX_WAIT_S = 0.1
#: GIL switch interval [s] of a process with a loop (Python's default is 5 ms).
SWITCH_INTERVAL_S = 2e-4
#: A direct subscription whose callback has never fired, with a message waiting this long after
#: start() [s], is moved to the wait set (some rmw implementations accept the callback, never call it).
DIRECT_TIMEOUT_S = 2.0
#: Period of the WARN status on /diagnostics after a fallback [s].
FALLBACK_STATUS_PERIOD_S = 1.0


class FastLoopError(IpbError, ValueError):
    """A loop used in a way that would deadlock or lose messages."""


class _NeverInExecutor(CallbackGroup):
    """A callback group whose entities the executor never runs (the loop takes them)."""

    def can_execute(self, entity):
        return False

    def beginning_execution(self, entity):
        return False

    def ending_execution(self, entity):
        pass


class LockedCallbacks:
    """Wraps executor-side callbacks so they run under the loop's lock."""

    def __init__(self, lock):
        self.lock = lock

    def __call__(self, fn):
        def locked(*args, **kwargs):
            with self.lock:
                return fn(*args, **kwargs)
        return locked


class FastLoop:
    """Raw subscriptions and timers of ``node`` served by one thread with a reused wait set.

    Parameters
    ----------
    node : rclpy.node.Node
        The node the entities belong to.
    name : str
        Thread name.
    realtime_priority : int
        0 (default): normal scheduling.  1..99: the loop thread (and the DDS
        threads the process has when it starts, which deliver its messages)
        run under ``SCHED_FIFO`` at this priority (:mod:`ipb_msgs.realtime`);
        if the OS refuses, one warning says why and the loop runs as before.

    Attributes
    ----------
    lock : threading.RLock
        Held while a loop callback runs; take it in executor callbacks that
        touch the same state (or wrap them with :attr:`locked`).
    batches : int
        Wake-ups that handled at least one message (executor path: messages).
    path : str
        ``"waitset"`` (the loop's own wait set) or ``"executor"`` (the public path).
    fallbacks : list of str
        Why a fast path is not used, one line each (empty: every path as asked).
    """

    def __init__(self, node, name="ipb-fast-loop", realtime_priority=0):
        self.node = node
        self.name = name
        self.realtime_priority = check_priority(realtime_priority)
        self.realtime = None  # after start: True/False whether SCHED_FIFO was granted
        self.lock = threading.RLock()
        self.locked = LockedCallbacks(self.lock)
        self._group = _NeverInExecutor()
        self._subs = []    # (subscription, callback(bytes), drain)
        self._executor_subs = []  # (subscription, callback(bytes)) on the executor path
        self._timers = []  # (timer, callback())
        self._direct_pending = []  # (subscription, take-all) registered by start()
        self._direct = []  # (rcl_callbacks.Registration, callback, drain) of direct subscriptions
        self._unproven = False  # a direct subscription's callback has not fired yet
        self._watchdogs = []
        self._guard = GuardCondition(None, None, context=node.context)
        self.fallbacks = []
        self._fallback_timer = None
        self._diagnostics = DiagnosticsPublisher(node)  # before start(): no DDS entity after it
        problem = private_api.waitset_problem() if _rclpy is not None else "rclpy has no _rclpy module"
        self.path = "executor" if problem else "waitset"
        if problem:
            self._fell_back(f"wait-set loop not used ({problem}): the executor serves its entities")
        self._started_at = None
        self._version = 0  # bumped by each subscribe/timer: the loop rebuilds its wait set
        self._stopping = False
        self._thread = None
        self.batches = 0
        self.error = None

    def subscribe(self, msg_type, topic, callback, qos, drain=True, direct=False):
        """Subscribe ``topic``; ``callback(data: bytes)`` gets each serialized message.

        May be called while the loop runs (the recorder discovers topics);
        the loop rebuilds its wait set at its next wake-up.  ``drain`` takes
        every queued message per wake-up (bursts: one wait for many); False
        takes one (a steady stream of one message per wake-up, such as the
        controller's JointStates, saves the take that finds the queue empty).
        ``direct``: the callback runs in the DDS thread that received the
        message (under :attr:`lock`, every queued message per call), not in
        the loop thread; the subscription is then not in the wait set.
        """
        quiet = SubscriptionEventCallbacks(use_default_callbacks=False)
        if self.path == "executor":
            sub = self.node.create_subscription(msg_type, topic, self._counted(callback), qos, raw=True,
                                                event_callbacks=quiet)
            with self.lock:
                self._executor_subs.append((sub, callback))
            return sub
        sub = self.node.create_subscription(msg_type, topic, _never_called, qos, raw=True,
                                            callback_group=self._group, event_callbacks=quiet)
        if direct:
            if self._thread is not None:
                raise FastLoopError("direct subscriptions must be made before start()")
            handle = sub.handle

            def take_all():
                with handle:
                    self._take(handle, msg_type, callback, True)
            self._direct_pending.append((sub, take_all, callback, drain))
            return sub
        with self.lock:
            self._subs.append((sub, callback, drain))
            self._version += 1
        self._wake()
        return sub

    def timer(self, period, callback):
        """A ROS timer of ``period`` [s] on the node's clock (sim time if the node uses it)."""
        if self.path == "executor":
            return self.node.create_timer(period, self.locked(callback))
        tmr = self.node.create_timer(period, _never_called, callback_group=self._group)
        with self.lock:
            self._timers.append((tmr, callback))
            self._version += 1
        self._wake()
        return tmr

    def watchdog(self, first, period, callback, kernel=True):
        """A :class:`Watchdog`: ``callback()`` ``first`` s after its last feed, then every ``period`` s.

        ``kernel``: serve it by a kernel timer in its own thread where it can
        (see :class:`Watchdog`); False: always a ROS timer of the loop thread.
        """
        dog = Watchdog(self, first, period, callback, kernel)
        self._watchdogs.append(dog)
        return dog

    def _direct_failed(self, exc):
        if self._stopping or not self.node.context.ok():
            return  # shutdown raced a take or a publish: a clean stop
        if self.error is None:
            self.error = exc
            self.node.get_logger().error(f"{self.name}: {type(exc).__name__}: {exc}")

    def start(self):
        """Start the loop thread (after the node created everything).

        Also shortens the process's GIL switch interval to :data:`SWITCH_INTERVAL_S`:
        with Python's default (5 ms) a loop thread woken while the executor thread
        runs Python code waits up to 5 ms for the interpreter.
        """
        if sys.getswitchinterval() > SWITCH_INTERVAL_S:
            sys.setswitchinterval(SWITCH_INTERVAL_S)
        # Direct callbacks from here on.  Not earlier: creating a DDS reader, writer or service
        # waits for the receive threads to be idle, and a receive thread inside a direct callback
        # waits for the GIL, which the creating thread holds (rclpy does not release it there) -
        # a deadlock seen in 3 of 8 start-ups when the callbacks were registered in subscribe().
        # So the node must create no DDS entity after start() either.
        self._started_at = time.monotonic()
        if self.path == "executor":
            return self
        for sub, take_all, callback, drain in self._direct_pending:
            try:
                self._direct.append((on_new_message(sub, take_all, self._direct_failed), callback, drain))
            except CallbackError as exc:
                self._to_wait_set(sub, callback, drain, f"direct callback of {sub.topic_name} not used ({exc})")
        self._direct_pending = []
        self._unproven = bool(self._direct)
        self._thread = threading.Thread(target=self._run, name=self.name, daemon=True)
        self._thread.start()
        return self

    def _wake(self):
        if self._thread is None:
            return
        try:
            self._guard.trigger()
        except Exception:  # the context is already gone: the loop sees it within MAX_WAIT_S
            pass

    def stop(self, timeout=2.0):
        """Stop and join the loop thread (direct callbacks and watchdogs first); idempotent."""
        self._stopping = True
        for reg, _cb, _drain in self._direct:
            try:
                reg.clear()
            except Exception:  # noqa: BLE001 - the subscription is already destroyed
                pass
        for dog in self._watchdogs:
            dog.close()
        self._wake()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)
        self._thread = None

    def drain(self, budget=1.0):
        """Stop the loop, then hand every message still queued to its callback; returns how many.

        For a node that must keep what arrived before it stops (the recorder:
        its sources stop first, but a recorder starved of CPU may be seconds
        behind them).  Call it while the context is still up (``on_stop``).
        Each subscription is taken until empty or until ``budget`` [s] has
        passed (a source that still publishes cannot keep it here for ever).
        """
        self.stop()
        end = time.monotonic() + budget
        with self.lock:
            entries = ([(s, cb) for s, cb, _drain in self._subs]
                       + [(reg.subscription, cb) for reg, cb, _drain in self._direct]
                       + list(self._executor_subs))
        taken = 0
        for sub, callback in entries:
            while time.monotonic() < end:
                try:
                    with sub.handle:
                        got = sub.handle.take_message(sub.msg_type, True)
                except Exception:  # noqa: BLE001 - the context or the subscription is already gone
                    break
                if got is None:
                    break
                with self.lock:
                    callback(got[0])
                taken += 1
        return taken

    def _run(self):
        self.realtime = apply_to_loop_thread(self.realtime_priority, self.name, self.node.get_logger())
        name_native_thread(self.name)
        context = self.node.context
        guard = self._guard.handle
        timeout_ns = int(MAX_WAIT_S * 1e9)
        built = None
        try:
            while not self._stopping:
                if built != self._version:  # (re)build for the current entities
                    with self.lock:
                        built = self._version
                        subs = [(s.handle, s.msg_type, cb, drain) for s, cb, drain in self._subs]
                        timers = [(t.handle, cb) for t, cb in self._timers]
                    with context.handle:
                        wait_set = _rclpy.WaitSet(len(subs), 1, len(timers), 0, 0, 0, context.handle)
                # One iteration per wake-up, measured at 1 kHz (thread CPU time): the wait
                # itself ~40 us, a take ~8 us, a Float64 publish over shared memory ~55 us;
                # readiness is asked by index (no lists of pointers built per wake-up).
                with context.handle:
                    if not context.handle.ok():
                        break
                    wait_set.clear_entities()
                    for sub in subs:
                        wait_set.add_subscription(sub[0])
                    for tmr in timers:
                        wait_set.add_timer(tmr[0])
                    wait_set.add_guard_condition(guard)
                    wait_set.wait(timeout_ns)
                    alive = context.handle.ok()
                if self._stopping or not alive:
                    break
                if self._unproven:
                    self._probe_direct()
                for i, (handle, cb) in enumerate(timers):
                    if wait_set.is_ready("timer", i):
                        handle.call_timer()
                        with self.lock:
                            cb()
                woke = False
                for i, (handle, msg_type, cb, drain) in enumerate(subs):
                    if wait_set.is_ready("subscription", i):
                        woke = True
                        self._take(handle, msg_type, cb, drain)
                if woke:
                    self.batches += 1
        except Exception as exc:  # noqa: BLE001 - decided below
            if context.ok() and not self._stopping:
                self.error = exc
                raise
            # shutdown raced a publish or a take ("context is invalid"): a clean stop

    def _counted(self, callback):
        def served(data):
            with self.lock:
                self.batches += 1
                callback(data)
        return served

    def _fell_back(self, reason):
        """Record and log a fallback; a WARN on /diagnostics every second from now on."""
        self.fallbacks.append(reason)
        self.node.get_logger().warning(f"{self.name}: {reason}")
        if self._fallback_timer is None:
            self._fallback_timer = self.node.create_timer(FALLBACK_STATUS_PERIOD_S, self._publish_fallbacks)
        self._publish_fallbacks()

    def _publish_fallbacks(self):
        try:
            self._diagnostics.publish("fast path", WARN, "; ".join(self.fallbacks),
                                      {"path": self.path, "fallbacks": len(self.fallbacks)})
        except Exception:  # noqa: BLE001 - the context is going away: nothing to report to
            pass

    def _to_wait_set(self, sub, callback, drain, reason):
        with self.lock:
            self._subs.append((sub, callback, drain))
            self._version += 1
        self._fell_back(f"{reason}: served by the wait set")
        self._wake()

    def _probe_direct(self):
        """Move direct subscriptions whose callback never fired although a message waits."""
        if time.monotonic() - self._started_at < DIRECT_TIMEOUT_S:
            return
        for entry in [e for e in self._direct if e[0].calls == 0]:
            reg, callback, drain = entry
            sub = reg.subscription
            with self.lock:
                with sub.handle:
                    got = None if reg.calls else sub.handle.take_message(sub.msg_type, True)
                if got is None:
                    continue  # it fired meanwhile, or nothing was published yet: nothing to judge by
                callback(got[0])  # the oldest message: delivered before any later one
            reg.clear()  # outside the lock: a call in progress takes it to finish
            self._direct.remove(entry)
            self._to_wait_set(sub, callback, drain, f"direct callback of {sub.topic_name} never fired "
                                                    f"with a message waiting {DIRECT_TIMEOUT_S:g} s after start")
        self._unproven = any(e[0].calls == 0 for e in self._direct)

    def _take(self, handle, msg_type, cb, drain):
        """The oldest queued message of one subscription, or all of them with ``drain``."""
        while True:
            got = handle.take_message(msg_type, True)
            if got is None:
                return
            with self.lock:
                cb(got[0])
            if not drain:  # more queued: the subscription is still ready at the next wait
                return


def _never_called(*_args):
    """Callback of entities the executor never runs (see :class:`_NeverInExecutor`)."""
