"""ipb_msgs.cdr against rclpy's own (de)serialization of the same messages."""
import math

import pytest

from ipb_msgs.cdr import (CdrError, JointStateDecoder, JointStateEncoder, decode_float64,
                          encode_float64, encode_uint8)


def _js(stamp, names, position, velocity=(), effort=(), frame_id=""):
    from sensor_msgs.msg import JointState

    msg = JointState()
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame_id
    msg.name, msg.position, msg.velocity, msg.effort = list(names), list(position), list(velocity), list(effort)
    return msg


@pytest.mark.parametrize("t, position, velocity", [
    (1.5, (0.1, 3.0), (0.2, -1.0)),
    (12345.000001, (0.1, 3.0), None),
    (0.0, (-1e-3, 2.0), (0.0, 0.0)),
    (1797432192.999999999, (math.inf, -0.0), (1e300, -1e-300)),
])
def test_encoded_joint_state_deserializes_to_the_same_message(t, position, velocity):
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState

    msg = deserialize_message(JointStateEncoder().encode(t, position, velocity), JointState)
    sec = math.floor(t)
    assert msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9 == pytest.approx(t, abs=1e-9)
    assert msg.header.stamp.nanosec < 1_000_000_000 and msg.header.stamp.sec in (sec, sec + 1)
    assert list(msg.name) == ["cart", "pendulum"] and msg.header.frame_id == ""
    assert list(msg.position) == list(position)
    assert list(msg.velocity) == ([] if velocity is None else list(velocity))
    assert list(msg.effort) == []


@pytest.mark.parametrize("names, position, velocity, effort, frame_id, want_pos, want_vel", [
    (["cart", "pendulum"], [0.1, 3.0], [0.2, -1.0], [], "", (0.1, 3.0), (0.2, -1.0)),
    (["pendulum", "cart"], [1.0, 2.0], [3.0, 4.0], [], "", (2.0, 1.0), (4.0, 3.0)),
    (["a", "pendulum", "cart"], [9.0, 1.0, 2.0], [], [1.0, 2.0, 3.0], "base_link", (2.0, 1.0), None),
    (["a", "pendulum", "cart"], [9.0, 1.0, 2.0], [5.0, 6.0, 7.0], [1.0, 2.0, 3.0], "xyz", (2.0, 1.0),
     (7.0, 6.0)),
    (["cart_joint_long_name", "cart", "pendulum"], [0.0, 0.5, 0.25], [1.0], [], "", (0.5, 0.25), None),
])
def test_decoder_reads_what_rclpy_serializes(names, position, velocity, effort, frame_id, want_pos,
                                             want_vel):
    from rclpy.serialization import serialize_message

    data = serialize_message(_js((7, 250_000_000), names, position, velocity, effort, frame_id))
    decoder = JointStateDecoder()
    for _ in range(2):  # the second message takes the cached layout
        t, pos, vel = decoder.decode(data)
        assert t == 7.25 and pos == want_pos
        if want_vel is None:
            assert all(math.isnan(v) for v in vel) and len(vel) == 2
        else:
            assert vel == want_vel


def test_decoder_follows_a_change_of_joint_names():
    from rclpy.serialization import serialize_message

    decoder = JointStateDecoder()
    a = serialize_message(_js((1, 0), ["cart", "pendulum"], [1.0, 2.0]))
    b = serialize_message(_js((2, 0), ["pendulum", "cart"], [1.0, 2.0]))
    assert decoder.decode(a)[1] == (1.0, 2.0)
    assert decoder.decode(b)[1] == (2.0, 1.0)
    assert decoder.decode(a)[1] == (1.0, 2.0)


@pytest.mark.parametrize("names, position, match", [
    (["cart"], [1.0], "lacks joint 'pendulum'"),
    (["cart", "pendulum"], [1.0], "position length"),
])
def test_decoder_refuses_messages_off_the_contract(names, position, match):
    from rclpy.serialization import serialize_message

    with pytest.raises(CdrError, match=match):
        JointStateDecoder().decode(serialize_message(_js((0, 0), names, position)))


@pytest.mark.parametrize("data", [b"", b"\x00\x01\x00\x00", b"\x00\x00\x00\x00" + bytes(40),
                                  JointStateEncoder().encode(1.0, (0.0, 0.0))[:30]])
def test_decoder_refuses_truncated_or_foreign_bytes(data):
    with pytest.raises(CdrError):
        JointStateDecoder().decode(data)


@pytest.mark.parametrize("value", [0.0, -3.25, 12.0, math.inf, 1e-308])
def test_float64_matches_rclpy(value):
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import Float64

    assert deserialize_message(encode_float64(value), Float64).data == value
    assert decode_float64(serialize_message(Float64(data=value))) == value


def test_float64_refuses_short_bytes():
    with pytest.raises(CdrError):
        decode_float64(b"\x00\x01\x00\x00\x00")


@pytest.mark.parametrize("value", [0, 7, 255])
def test_uint8_matches_rclpy(value):
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import UInt8

    assert deserialize_message(encode_uint8(value), UInt8).data == value
    assert len(encode_uint8(value)) == len(serialize_message(UInt8(data=value)))
