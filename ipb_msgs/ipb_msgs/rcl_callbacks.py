"""Run a subscription's Python callback in the DDS thread that received the message.

A wait-set loop (:mod:`ipb_msgs.fast_loop`) costs two thread wake-ups per
message: the DDS library's receive thread gets the sample and signals a
condition, then the loop thread wakes from ``rcl_wait`` (which attaches and
detaches the entities' conditions on every call) and takes it.  On this VM a
wake-up (a futex wait and its wake) is the dearest thing a 1 kHz cycle does.
rcl's "on new message" callback (``rcl_subscription_set_on_new_message_callback``,
what rclcpp's EventsExecutor uses) is called by the receive thread itself when
the sample is in the reader's history, so the callback can take and answer it
there: one wake-up per message, no wait set.

The callback runs on a thread Python did not create.  ctypes takes the GIL
for it and, by default, creates and deletes a Python thread state on every
call; :func:`on_new_message` keeps one thread state per DDS thread for the
process's life instead.  Every exception is caught (nothing may unwind into
the DDS library) and handed to ``on_error``.  :meth:`Registration.clear`
unregisters (it waits for a running call to finish); an ``atexit`` hook
clears whatever is still registered before the interpreter shuts down, so a
late sample never calls into a finalizing interpreter.

This is rcl's C API reached past rclpy: :func:`ipb_msgs.private_api.rcl_callback_problem`
checks the rcl/rclpy versions and the symbol first, and registration raises
:class:`CallbackUnavailable` when they are not the tested ones or when the rmw
answers ``RCL_RET_UNSUPPORTED``; :class:`ipb_msgs.fast_loop.FastLoop` then
serves the subscription by the public executor path instead.
"""
import atexit
import ctypes
import threading

from . import private_api
from .errors import IpbError

#: ``void (*)(const void * user_data, size_t number_of_events)`` (rcl_event_callback_t).
EVENT_CALLBACK = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_size_t)

_lib = None
_pinned = set()  # ids of foreign threads whose Python thread state is kept
_live = set()    # registrations not yet cleared
_guard = threading.Lock()


class CallbackError(IpbError, ValueError):
    """rcl refused to (un)register the callback; ``code`` is rcl's return value (None: not asked)."""

    def __init__(self, message, code=None):
        super().__init__(message)
        self.code = code


class CallbackUnavailable(CallbackError):
    """The callback cannot be used here: untested rcl/rclpy, no symbol, or the rmw does not support it."""


def _rcl():
    global _lib
    if _lib is None:
        lib = ctypes.CDLL("librcl.so")  # the one rclpy loaded (same soname)
        fn = lib.rcl_subscription_set_on_new_message_callback
        fn.argtypes = (ctypes.c_void_p, EVENT_CALLBACK, ctypes.c_void_p)
        fn.restype = ctypes.c_int
        _lib = lib
    return _lib


def _pin_thread_state():
    """Keep this (foreign) thread's Python thread state: one extra GIL-state hold, never released."""
    ident = threading.get_ident()
    if ident not in _pinned:
        ctypes.pythonapi.PyGILState_Ensure()
        _pinned.add(ident)


class Registration:
    """A registered on-new-message callback; :meth:`clear` before the subscription is destroyed."""

    def __init__(self, subscription, fn, on_error):
        self.subscription = subscription
        self.calls = 0
        self._fn, self._on_error = fn, on_error
        self._c_callback = EVENT_CALLBACK(self._call)  # referenced here: ctypes must not free it
        self._set(self._c_callback)
        with _guard:
            _live.add(self)

    def _call(self, _user_data, _count):
        try:
            _pin_thread_state()
            self.calls += 1
            self._fn()
        except BaseException as exc:  # noqa: BLE001 - nothing may unwind into the DDS thread
            try:
                self._on_error(exc)
            except BaseException:  # noqa: BLE001
                pass

    def _set(self, callback, missing_ok=False):
        handle = self.subscription.handle
        try:
            handle.__enter__()  # rclpy's InvalidHandle once the subscription's destruction began
        except Exception:  # noqa: BLE001
            if missing_ok:
                return
            raise
        try:
            ret = _rcl().rcl_subscription_set_on_new_message_callback(handle.pointer, callback, None)
        finally:
            handle.__exit__(None, None, None)
        if ret == private_api.RCL_RET_UNSUPPORTED:
            raise CallbackUnavailable("the rmw does not support on-new-message callbacks "
                                      "(RCL_RET_UNSUPPORTED)", ret)
        if ret != 0:
            raise CallbackError(f"rcl_subscription_set_on_new_message_callback returned {ret}", ret)

    def clear(self):
        """Unregister (waits for a call in progress); idempotent.

        A subscription already destroyed took its callback with it: nothing to do.
        """
        with _guard:
            if self not in _live:
                return
            _live.discard(self)
        self._set(ctypes.cast(None, EVENT_CALLBACK), missing_ok=True)


def on_new_message(subscription, fn, on_error):
    """Call ``fn()`` in the DDS receive thread whenever ``subscription`` has new messages.

    Parameters
    ----------
    subscription : rclpy.subscription.Subscription
        Its messages are taken by ``fn`` itself (``subscription.handle.take_message``).
    fn : callable
        Called with no argument, possibly for several messages at once (take until empty).
    on_error : callable
        ``on_error(exc)`` for any exception ``fn`` raised (it must not raise).

    Returns
    -------
    Registration

    Raises
    ------
    CallbackUnavailable
        Not the tested rcl/rclpy (:func:`ipb_msgs.private_api.rcl_callback_problem`), or
        the rmw does not support the callback.
    """
    problem = private_api.rcl_callback_problem()
    if problem:
        raise CallbackUnavailable(f"rcl on-new-message callback not used: {problem}")
    return Registration(subscription, fn, on_error)


@atexit.register
def _clear_all():
    for reg in list(_live):
        try:
            reg.clear()
        except Exception:  # noqa: BLE001 - the subscription may be gone already
            pass
