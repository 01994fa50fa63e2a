"""ipb_msgs.rcl_callbacks: rcl's on-new-message callback, registered and cleared safely."""
import time

import pytest

from ipb_msgs.cdr import encode_float64

pytestmark = pytest.mark.ros


def _wait(predicate, timeout=20.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end and not predicate():
        time.sleep(0.005)
    return predicate()


def test_callback_is_called_per_message_until_cleared(ros_node):
    from std_msgs.msg import Float64
    from ipb_msgs import qos
    from ipb_msgs.rcl_callbacks import on_new_message

    sub = ros_node.create_subscription(Float64, "/ipb_test/rclcb", lambda m: None, qos.RECORD_RELIABLE, raw=True)
    pub = ros_node.create_publisher(Float64, "/ipb_test/rclcb", qos.RECORD_RELIABLE)
    taken, errors = [], []

    def take():
        while (got := sub.handle.take_message(Float64, True)) is not None:
            taken.append(got[0])

    reg = on_new_message(sub, take, errors.append)
    assert _wait(lambda: pub.get_subscription_count() > 0)
    for k in range(10):
        pub.publish(encode_float64(float(k)))
    assert _wait(lambda: len(taken) == 10) and errors == []
    assert taken[3] == encode_float64(3.0) and reg.calls >= 1
    reg.clear()
    reg.clear()  # idempotent
    calls = reg.calls
    pub.publish(encode_float64(99.0))
    time.sleep(0.1)
    assert reg.calls == calls and len(taken) == 10


def test_errors_go_to_on_error_and_clear_after_destroy_is_a_no_op(ros_node):
    from std_msgs.msg import Float64
    from ipb_msgs import qos
    from ipb_msgs.rcl_callbacks import on_new_message

    sub = ros_node.create_subscription(Float64, "/ipb_test/rclcb_err", lambda m: None, qos.RECORD_RELIABLE,
                                       raw=True)
    pub = ros_node.create_publisher(Float64, "/ipb_test/rclcb_err", qos.RECORD_RELIABLE)
    errors = []
    reg = on_new_message(sub, lambda: 1 / 0, errors.append)
    assert _wait(lambda: pub.get_subscription_count() > 0)
    pub.publish(encode_float64(1.0))
    assert _wait(lambda: errors)
    assert isinstance(errors[0], ZeroDivisionError), errors
    ros_node.destroy_subscription(sub)
    reg.clear()  # the callback went with the subscription
