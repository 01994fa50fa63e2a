"""ipb_msgs.fast_loop: raw subscriptions and timers served outside the executor."""
import threading
import time

import pytest

from ipb_msgs.cdr import decode_float64, encode_float64

pytestmark = pytest.mark.ros


def _wait(predicate, timeout=20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not predicate():
        time.sleep(0.01)
    return predicate()


def test_loop_takes_every_message_raw_and_runs_its_timer(ros_node):
    from std_msgs.msg import Float64
    from ipb_msgs import qos
    from ipb_msgs.fast_loop import FastLoop

    got, ticks, threads = [], [], set()
    loop = FastLoop(ros_node)
    loop.subscribe(Float64, "/ipb_test/fast", lambda data: (got.append(decode_float64(data)),
                                                            threads.add(threading.current_thread().name)),
                   qos.RECORD_RELIABLE)
    loop.timer(0.01, lambda: ticks.append(time.monotonic()))
    loop.start()
    pub = ros_node.create_publisher(Float64, "/ipb_test/fast", qos.RECORD_RELIABLE)
    try:
        assert _wait(lambda: pub.get_subscription_count() > 0)
        for k in range(200):
            pub.publish(encode_float64(float(k)) if k % 2 else Float64(data=float(k)))
        assert _wait(lambda: len(got) == 200), len(got)
        assert _wait(lambda: len(ticks) >= 5)
    finally:
        loop.stop()
    assert got == [float(k) for k in range(200)]  # in order, bytes and message objects alike
    assert threads == {"ipb-fast-loop"} and loop.batches >= 1
    assert loop._thread is None


def test_a_subscription_added_while_running_is_served(ros_node):
    from std_msgs.msg import Float64
    from ipb_msgs import qos
    from ipb_msgs.fast_loop import FastLoop

    got = []
    loop = FastLoop(ros_node).start()
    try:
        time.sleep(0.2)
        loop.subscribe(Float64, "/ipb_test/late", lambda data: got.append(decode_float64(data)),
                       qos.RECORD_RELIABLE)
        pub = ros_node.create_publisher(Float64, "/ipb_test/late", qos.RECORD_RELIABLE)
        assert _wait(lambda: pub.get_subscription_count() > 0)
        pub.publish(Float64(data=2.5))
        assert _wait(lambda: got == [2.5])
    finally:
        loop.stop()


@pytest.mark.parametrize("budget, expected", [(5.0, 300), (0.0, 0)])
@pytest.mark.parametrize("private_api", ["1", "0"])  # the wait set, the executor path
def test_drain_stops_the_loop_and_takes_what_is_still_queued(ros_node, monkeypatch, private_api,
                                                              budget, expected):
    from std_msgs.msg import Float64
    from ipb_msgs import qos
    from ipb_msgs.fast_loop import FastLoop

    monkeypatch.setenv("IPB_PRIVATE_API", private_api)
    got = []
    loop = FastLoop(ros_node)  # not started, nothing spun: everything published stays queued
    assert loop.path == ("waitset" if private_api == "1" else "executor")
    loop.subscribe(Float64, "/ipb_test/drain", lambda data: got.append(decode_float64(data)),
                   qos.RECORD_RELIABLE)
    pub = ros_node.create_publisher(Float64, "/ipb_test/drain", qos.RECORD_RELIABLE)
    assert _wait(lambda: pub.get_subscription_count() > 0)
    for k in range(300):
        pub.publish(Float64(data=float(k)))
    assert pub.wait_for_all_acked(rclpy_duration(10.0))
    assert loop.drain(budget) == expected
    assert got == [float(k) for k in range(expected)]  # in order, the oldest first


def rclpy_duration(seconds):
    from rclpy.duration import Duration

    return Duration(seconds=seconds)


def test_executor_never_runs_the_loops_entities(ros_node):
    import rclpy
    from std_msgs.msg import Float64
    from ipb_msgs import qos
    from ipb_msgs.fast_loop import FastLoop

    loop = FastLoop(ros_node)  # not started: nobody takes the messages
    loop.subscribe(Float64, "/ipb_test/own", lambda data: None, qos.RECORD_RELIABLE)
    pub = ros_node.create_publisher(Float64, "/ipb_test/own", qos.RECORD_RELIABLE)
    assert _wait(lambda: pub.get_subscription_count() > 0)
    pub.publish(Float64(data=1.0))
    for _ in range(20):  # the executor must neither call the placeholder nor raise
        rclpy.spin_once(ros_node, timeout_sec=0.01)
    loop.stop()


def test_context_shutdown_ends_the_loop_quietly():
    import rclpy
    from std_msgs.msg import Float64
    from ipb_msgs import qos
    from ipb_msgs.fast_loop import FastLoop

    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("ipb_test_fast_shutdown", context=context)
    pub = node.create_publisher(Float64, "/ipb_test/shutdown", qos.COMMAND)
    loop = FastLoop(node)
    loop.timer(0.001, lambda: pub.publish(encode_float64(1.0)))  # publishing when the context goes
    loop.start()
    time.sleep(0.2)
    rclpy.shutdown(context=context)
    thread = loop._thread
    thread.join(5.0)
    assert not thread.is_alive() and loop.error is None
    loop.stop()
    node.destroy_node()


def test_direct_subscription_is_served_outside_the_loop_thread_until_stop(ros_node):
    from std_msgs.msg import Float64
    from ipb_msgs import qos
    from ipb_msgs.fast_loop import FastLoop

    got, threads = [], set()
    loop = FastLoop(ros_node)
    loop.subscribe(Float64, "/ipb_test/direct", lambda data: (got.append(decode_float64(data)),
                                                              threads.add(threading.current_thread().name)),
                   qos.RECORD_RELIABLE, direct=True)
    # every DDS entity before start(): creating one while a direct callback waits for the GIL deadlocks
    pub = ros_node.create_publisher(Float64, "/ipb_test/direct", qos.RECORD_RELIABLE)
    loop.start()
    try:
        assert _wait(lambda: pub.get_subscription_count() > 0)
        for k in range(100):
            pub.publish(encode_float64(float(k)))
        assert _wait(lambda: len(got) == 100), len(got)
    finally:
        loop.stop()
    assert got == [float(k) for k in range(100)]
    assert "ipb-fast-loop" not in threads and loop.batches == 0  # never the loop thread's work
    assert loop._direct[0][0].calls >= 1 and loop.fallbacks == []
    pub.publish(encode_float64(-1.0))  # unregistered by stop(): nobody takes it any more
    time.sleep(0.1)
    assert got[-1] == 99.0


def test_direct_subscription_after_start_is_refused(ros_node):
    from std_msgs.msg import Float64
    from ipb_msgs import qos
    from ipb_msgs.fast_loop import FastLoop, FastLoopError

    loop = FastLoop(ros_node).start()
    try:
        with pytest.raises(FastLoopError, match="before start"):
            loop.subscribe(Float64, "/ipb_test/direct_late", lambda data: None, qos.SENSOR, direct=True)
    finally:
        loop.stop()


def test_direct_callback_errors_are_kept_not_raised_into_dds(ros_node):
    from std_msgs.msg import Float64
    from ipb_msgs import qos
    from ipb_msgs.fast_loop import FastLoop

    def boom(_data):
        raise ZeroDivisionError("law failed")

    loop = FastLoop(ros_node)
    loop.subscribe(Float64, "/ipb_test/direct_err", boom, qos.RECORD_RELIABLE, direct=True)
    pub = ros_node.create_publisher(Float64, "/ipb_test/direct_err", qos.RECORD_RELIABLE)
    loop.start()
    try:
        assert _wait(lambda: pub.get_subscription_count() > 0)
        pub.publish(encode_float64(1.0))
        assert _wait(lambda: loop.error is not None)
    finally:
        loop.stop()
    assert isinstance(loop.error, ZeroDivisionError)


def test_watchdog_fires_once_unfed_then_each_period_and_feeding_postpones_it(ros_node):
    from ipb_msgs.fast_loop import FastLoop

    fires = []
    loop = FastLoop(ros_node)
    dog = loop.watchdog(0.005, 0.002, lambda: fires.append(loop.lock._is_owned()))
    loop.start()
    try:
        assert dog.steady  # no sim time: a kernel timer, re-armed without a wake-up
        assert _wait(lambda: len(fires) >= 5)  # unfed: first tick, then one per period
        dog.first_ns = int(60e9)  # from now on a feed postpones the next tick by a minute
        dog.feed()
        seen = len(fires)
        time.sleep(0.2)
        assert len(fires) <= seen + 1  # at most the tick that was already running
    finally:
        loop.stop()
    assert all(fires)  # every tick under the loop's lock


def test_watchdog_on_sim_time_is_a_ros_timer_of_the_loop():
    import rclpy
    from rclpy.parameter import Parameter
    from ipb_msgs.fast_loop import FastLoop

    context = rclpy.context.Context()
    rclpy.init(context=context)
    node = rclpy.create_node("ipb_test_fast_sim_dog", context=context,
                             parameter_overrides=[Parameter("use_sim_time", value=True)])
    try:
        loop = FastLoop(node)
        dog = loop.watchdog(0.015, 0.01, lambda: None)
        assert not dog.steady and len(loop._timers) == 1
        assert loop._timers[0][0].timer_period_ns == 15_000_000
        dog._fire()  # the first tick switches it to one per period; a feed back to the first delay
        assert loop._timers[0][0].timer_period_ns == 10_000_000
        dog.feed()
        assert loop._timers[0][0].timer_period_ns == 15_000_000
        loop.stop()
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)


def test_watchdog_without_kernel_timer_is_a_ros_timer_of_the_loop(ros_node):
    # Normal priority: the controller keeps its watchdog in the loop thread with its states.
    from ipb_msgs.fast_loop import FastLoop

    loop = FastLoop(ros_node)
    dog = loop.watchdog(0.015, 0.01, lambda: None, kernel=False)
    try:
        assert not dog.steady and len(loop._timers) == 1
        assert loop._timers[0][0].timer_period_ns == 15_000_000
    finally:
        loop.stop()


def _diagnostic_warnings(node, topic="/diagnostics"):
    from diagnostic_msgs.msg import DiagnosticArray
    got = []
    node.create_subscription(DiagnosticArray, topic, lambda m: got.extend(
        (s.name, s.level, s.message) for s in m.status), 10)
    return got


def test_forced_executor_path_serves_subscriptions_and_timers_and_warns(ros_node, monkeypatch):
    import rclpy
    from std_msgs.msg import Float64
    from ipb_msgs import qos
    from ipb_msgs.diagnostics import WARN
    from ipb_msgs.fast_loop import FastLoop

    monkeypatch.setenv("IPB_PRIVATE_API", "0")
    warnings = _diagnostic_warnings(ros_node)
    got, ticks = [], []
    loop = FastLoop(ros_node)
    assert loop.path == "executor" and "IPB_PRIVATE_API=0" in loop.fallbacks[0]
    loop.subscribe(Float64, "/ipb_test/public", lambda data: got.append(decode_float64(data)),
                   qos.RECORD_RELIABLE, direct=True)  # direct too: the executor serves it
    loop.timer(0.01, lambda: ticks.append(loop.lock._is_owned()))
    pub = ros_node.create_publisher(Float64, "/ipb_test/public", qos.RECORD_RELIABLE)
    loop.start()
    try:
        assert loop._thread is None  # no thread of its own: the executor runs everything
        assert _wait(lambda: pub.get_subscription_count() > 0)
        for k in range(50):
            pub.publish(encode_float64(float(k)))
        end = time.monotonic() + 20
        while time.monotonic() < end and (len(got) < 50 or len(ticks) < 3 or not warnings):
            rclpy.spin_once(ros_node, timeout_sec=0.05)
    finally:
        loop.stop()
    assert got == [float(k) for k in range(50)] and loop.batches == 50
    assert ticks and all(ticks)  # timer callbacks under the loop's lock
    assert any(name.endswith(": fast path") and level == WARN and "executor" in msg
               for name, level, msg in warnings), warnings


def test_untested_rclpy_version_falls_back_to_the_executor(ros_node, monkeypatch):
    from ipb_msgs import private_api
    from ipb_msgs.fast_loop import FastLoop

    real = private_api.package_version
    monkeypatch.setattr(private_api, "package_version",
                        lambda name: "8.0.0" if name == "rclpy" else real(name))
    loop = FastLoop(ros_node)
    loop.stop()
    assert loop.path == "executor" and "rclpy 8.0.0 is not the tested 7.1.x" in loop.fallbacks[0]


class _UnsupportedRcl:
    """librcl stand-in whose rmw answers RCL_RET_UNSUPPORTED."""

    @staticmethod
    def rcl_subscription_set_on_new_message_callback(*_args):
        from ipb_msgs.private_api import RCL_RET_UNSUPPORTED
        return RCL_RET_UNSUPPORTED


def _served_in_order(node, loop, topic, count=50):
    from std_msgs.msg import Float64
    from ipb_msgs import qos

    got = []
    loop.subscribe(Float64, topic, lambda data: got.append(decode_float64(data)), qos.RECORD_RELIABLE,
                   direct=True)
    pub = node.create_publisher(Float64, topic, qos.RECORD_RELIABLE)
    loop.start()
    try:
        assert _wait(lambda: pub.get_subscription_count() > 0)
        for k in range(count):
            pub.publish(encode_float64(float(k)))
        assert _wait(lambda: len(got) == count), len(got)
    finally:
        loop.stop()
    return got == [float(k) for k in range(count)]


def test_unsupported_callback_moves_the_subscription_to_the_wait_set(ros_node, monkeypatch):
    from ipb_msgs import rcl_callbacks
    from ipb_msgs.fast_loop import FastLoop

    monkeypatch.setattr(rcl_callbacks, "_rcl", lambda: _UnsupportedRcl)
    loop = FastLoop(ros_node)
    assert _served_in_order(ros_node, loop, "/ipb_test/unsupported")
    assert loop.path == "waitset" and loop._direct == [] and loop.batches >= 1
    assert "RCL_RET_UNSUPPORTED" in loop.fallbacks[0] and "wait set" in loop.fallbacks[0]


def test_callback_that_never_fires_is_detected_and_the_wait_set_takes_over(ros_node, monkeypatch):
    from ipb_msgs import fast_loop, rcl_callbacks

    # an rmw that accepts the callback (returns OK) and never calls it
    monkeypatch.setattr(rcl_callbacks.Registration, "_set", lambda self, callback, missing_ok=False: None)
    monkeypatch.setattr(fast_loop, "DIRECT_TIMEOUT_S", 0.3)
    loop = fast_loop.FastLoop(ros_node)
    assert _served_in_order(ros_node, loop, "/ipb_test/silent")
    assert loop._direct == [] and "never fired" in loop.fallbacks[0]


def test_waitset_only_setting_keeps_the_loop_but_not_the_callback(ros_node, monkeypatch):
    from ipb_msgs.fast_loop import FastLoop

    monkeypatch.setenv("IPB_PRIVATE_API", "waitset")
    loop = FastLoop(ros_node)
    assert _served_in_order(ros_node, loop, "/ipb_test/waitset_only")
    assert loop.path == "waitset" and "IPB_PRIVATE_API=waitset" in loop.fallbacks[0]
