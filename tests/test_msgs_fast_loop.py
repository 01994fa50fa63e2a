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
