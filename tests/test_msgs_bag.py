"""MCAP bags: rosbag2 layout, read back by the independent rosbags library, recovery."""
from pathlib import Path

import numpy as np
import pytest

from ipb_msgs import bag


def write_sample(path, n=500):
    with bag.BagWriter(path, chunk_size=4096) as w:
        for k in range(n):
            t = 100.0 + k * 0.002
            w.write_joint_state("/ipb/joint_states", t, [0.001 * k, 0.01 * k], [0.5, 5.0])
            w.write_float64("/ipb/motor/voltage", t, np.sin(k / 10))
        w.write_bool("/ipb/limit/left", 100.0, False)
    return path


def test_full_definition_has_every_dependency_in_rosbag2_format():
    text = bag.full_definition("sensor_msgs/msg/JointState")
    assert "std_msgs/Header header" in text
    assert "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" in text
    assert "\nMSG: builtin_interfaces/Time\n" in text
    assert text.count("MSG: ") == 2


def test_round_trip(tmp_path):
    path = write_sample(tmp_path / "a.mcap")
    t, pos, vel = bag.read_joint_states(path)
    assert len(t) == 500 and t[0] == pytest.approx(100.0)
    np.testing.assert_allclose(pos[10], [0.01, 0.1])
    tv, v = bag.read_float64(path)
    np.testing.assert_allclose(v[:3], np.sin(np.arange(3) / 10))
    assert bag.topics(path) == {"/ipb/joint_states": 500, "/ipb/motor/voltage": 500, "/ipb/limit/left": 1}


def test_independent_reader_sees_a_rosbag2_mcap(tmp_path):
    from mcap.reader import make_reader
    from rosbags.highlevel import AnyReader

    path = write_sample(tmp_path / "b.mcap")
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
    with AnyReader([Path(path)]) as r:
        msgs = [(c.topic, r.deserialize(raw, c.msgtype)) for c, _, raw in r.messages()]
    js = [m for topic, m in msgs if topic == "/ipb/joint_states"]
    assert len(js) == 500 and list(js[3].name) == ["cart", "pendulum"]
    assert js[3].header.stamp.sec == 100 and js[3].header.stamp.nanosec == 6_000_000


def test_recover_truncated_bag(tmp_path):
    path = write_sample(tmp_path / "c.mcap", n=2000)
    data = Path(path).read_bytes()
    broken = tmp_path / "broken.mcap"
    broken.write_bytes(data[: int(len(data) * 0.6)])
    with pytest.raises(bag.BagError):
        bag.read_joint_states(broken)
    n = bag.recover(broken, tmp_path / "fixed.mcap")
    assert 0.5 * 4000 < n < 0.65 * 4000
    t, pos, _ = bag.read_joint_states(tmp_path / "fixed.mcap")
    np.testing.assert_allclose(pos[:, 0], 0.001 * np.arange(len(t)))


@pytest.mark.parametrize("content", [b"", b"not an mcap at all" * 10])
def test_garbage_is_a_bag_error(tmp_path, content):
    path = tmp_path / "g.mcap"
    path.write_bytes(content)
    with pytest.raises(bag.BagError):
        bag.read_joint_states(path)
    with pytest.raises(bag.BagError):
        bag.recover(path, tmp_path / "out.mcap")


def test_missing_topic(tmp_path):
    path = write_sample(tmp_path / "d.mcap", n=5)
    with pytest.raises(bag.BagError, match="no messages on /ipb/vision/joint_states"):
        bag.read_joint_states(path, "/ipb/vision/joint_states")
