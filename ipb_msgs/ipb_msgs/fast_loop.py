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

The loop stops on :meth:`stop` (the node's ``close``) or when the context
shuts down (SIGINT): a publish that fails because the context just went
away ends the loop quietly instead of raising ``RCLError: publisher's
context is invalid``.
"""
import threading

from rclpy.callback_groups import CallbackGroup
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.guard_condition import GuardCondition
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

#: Longest single wait [s]: the loop checks for shutdown at least this often.
MAX_WAIT_S = 0.1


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

    Attributes
    ----------
    lock : threading.RLock
        Held while a loop callback runs; take it in executor callbacks that
        touch the same state (or wrap them with :attr:`locked`).
    batches : int
        Wake-ups that handled at least one message.
    """

    def __init__(self, node, name="ipb-fast-loop"):
        self.node = node
        self.name = name
        self.lock = threading.RLock()
        self.locked = LockedCallbacks(self.lock)
        self._group = _NeverInExecutor()
        self._subs = []    # (subscription, callback(bytes))
        self._timers = []  # (timer, callback())
        self._guard = GuardCondition(None, None, context=node.context)
        self._version = 0  # bumped by each subscribe/timer: the loop rebuilds its wait set
        self._stopping = False
        self._thread = None
        self.batches = 0
        self.error = None

    def subscribe(self, msg_type, topic, callback, qos):
        """Subscribe ``topic``; ``callback(data: bytes)`` gets each serialized message.

        May be called while the loop runs (the recorder discovers topics);
        the loop rebuilds its wait set at its next wake-up.
        """
        quiet = SubscriptionEventCallbacks(use_default_callbacks=False)
        sub = self.node.create_subscription(msg_type, topic, _never_called, qos, raw=True,
                                            callback_group=self._group, event_callbacks=quiet)
        with self.lock:
            self._subs.append((sub, callback))
            self._version += 1
        self._wake()
        return sub

    def timer(self, period, callback):
        """A ROS timer of ``period`` [s] on the node's clock (sim time if the node uses it)."""
        tmr = self.node.create_timer(period, _never_called, callback_group=self._group)
        with self.lock:
            self._timers.append((tmr, callback))
            self._version += 1
        self._wake()
        return tmr

    def start(self):
        """Start the loop thread (after the node created everything)."""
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
        """Stop and join the loop thread; idempotent."""
        self._stopping = True
        self._wake()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)
        self._thread = None

    def _run(self):
        context = self.node.context
        built = None
        try:
            while not self._stopping and context.ok():
                if built != self._version:  # (re)build for the current entities
                    with self.lock:
                        built = self._version
                        subs = [(s.handle, s.msg_type, cb) for s, cb in self._subs]
                        timers = [(t.handle, cb) for t, cb in self._timers]
                    with context.handle:
                        wait_set = _rclpy.WaitSet(len(subs), 1, len(timers), 0, 0, 0, context.handle)
                with context.handle:
                    wait_set.clear_entities()
                    for handle, _, _ in subs:
                        wait_set.add_subscription(handle)
                    for handle, _ in timers:
                        wait_set.add_timer(handle)
                    wait_set.add_guard_condition(self._guard.handle)
                    wait_set.wait(int(MAX_WAIT_S * 1e9))
                if self._stopping or not context.ok():
                    break
                ready_subs = wait_set.get_ready_entities("subscription")
                ready_timers = wait_set.get_ready_entities("timer")
                if ready_timers:
                    for handle, cb in timers:
                        if handle.pointer in ready_timers:
                            handle.call_timer()
                            with self.lock:
                                cb()
                if ready_subs:
                    self.batches += 1
                    for handle, msg_type, cb in subs:
                        if handle.pointer in ready_subs:
                            self._drain(handle, msg_type, cb)
        except Exception as exc:  # noqa: BLE001 - decided below
            if context.ok() and not self._stopping:
                self.error = exc
                raise
            # shutdown raced a publish or a take ("context is invalid"): a clean stop

    def _drain(self, handle, msg_type, cb):
        """Every message queued on one subscription, oldest first."""
        while True:
            got = handle.take_message(msg_type, True)
            if got is None:
                return
            with self.lock:
                cb(got[0])


def _never_called(*_args):
    """Callback of entities the executor never runs (see :class:`_NeverInExecutor`)."""
