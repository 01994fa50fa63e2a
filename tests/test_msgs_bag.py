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


def test_recover_into_an_unwritable_place_names_the_real_reason(tmp_path):
    path = write_sample(tmp_path / "e.mcap", n=5)
    fixed = tmp_path / "no-such-folder" / "fixed.mcap"
    with pytest.raises(bag.BagError, match=r"fixed.mcap: cannot write \(No such file or directory\)"):
        bag.recover(path, fixed)
    assert not fixed.exists()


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


def test_commands_stay_on_the_recorder_clock_when_the_stamps_are_on_it():
    from ipb_msgs.bag import commands_on_stamp_clock
    stamps = 1.7e9 + np.arange(5) * 0.002
    logs = stamps + 0.0004
    cmd = logs + 0.0003
    assert np.array_equal(commands_on_stamp_clock(stamps, logs, cmd), cmd)


def _lockstep_logs(n, late=(), drained=None):
    """Sim-time stamps (from 0, 2 ms) and wall-clock logs (4 ms apart: paced at 0.5x); command k
    is logged 1 ms after sample k, after sample k + 1 when ``k in late``, and the commands of a
    ``drained`` range only after all its samples (a recorder stall)."""
    stamps = np.arange(n) * 0.002
    logs = 1.7e9 + np.arange(n) * 0.004
    cmd = logs + 0.001
    for k in late:
        cmd[k] = logs[k + 1] + 0.0005
    if drained is not None:
        a, b = drained
        logs[a:b] = logs[a] + np.arange(b - a) * 1e-6
        cmd[a:b] = logs[b - 1] + (1 + np.arange(b - a)) * 1e-6
    return stamps, logs, cmd


@pytest.mark.parametrize("late, drained", [((), None), ((3,), None), ((2, 3, 7), None),
                                           ((), (2, 10)), ((11,), (3, 9))])
def test_lockstep_commands_take_the_stamp_of_the_sample_they_answer(late, drained):
    from ipb_msgs.bag import commands_on_stamp_clock
    stamps, logs, cmd = _lockstep_logs(14, late, drained)
    order = np.argsort(cmd, kind="stable")
    out = commands_on_stamp_clock(stamps, logs, cmd[order])
    assert np.array_equal(out, stamps[order])


def test_with_commands_missing_each_takes_the_last_sample_logged_before_it():
    from ipb_msgs.bag import commands_on_stamp_clock
    from ipb_msgs.finite import DataWarning
    stamps, logs, cmd = _lockstep_logs(20)
    keep = np.r_[0:5, 11:20]  # commands 5..10 never reached the bag
    with pytest.warns(DataWarning, match="14 commands for 20 samples"):
        out = commands_on_stamp_clock(stamps, logs, cmd[keep])
    assert np.array_equal(out, stamps[keep])


def test_read_commands_puts_a_lockstep_bag_on_sim_time(tmp_path):
    from ipb_msgs import contract
    from ipb_msgs.bag import BagWriter, read_commands
    path = tmp_path / "lockstep.mcap"
    wall0 = 1_700_000_000_000_000_000
    with BagWriter(path) as out:
        for k in range(4):
            log = wall0 + k * 4_000_000
            out.write_joint_state(contract.JOINT_STATES, k * 0.002, [0.0, 3.1], log_time_ns=log)
            out.write_float64(contract.MOTOR_VOLTAGE, (log + 1_000_000) * 1e-9, float(k))
    t, u = read_commands(str(path))
    assert np.allclose(t, [0.0, 0.002, 0.004, 0.006]) and list(u) == [0.0, 1.0, 2.0, 3.0]
