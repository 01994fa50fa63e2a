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


# --- the reading side refuses what is not a usable recording (issue 21 part 6) -------------------------
def _raw(path, encoding="cdr", schema=("sensor_msgs/msg/JointState", "ros2msg", None), data=b"\0\1\0\0" + b"\xff" * 36,
         topic="/ipb/joint_states"):
    from mcap.writer import Writer

    with open(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        sid = 0
        if schema:
            text = schema[2] if schema[2] is not None else bag.full_definition(schema[0]).encode()
            sid = w.register_schema(schema[0], schema[1], text)
        cid = w.register_channel(topic, encoding, sid)
        for k in range(3):
            w.add_message(cid, log_time=k + 1, data=data, publish_time=k + 1)
        w.finish()
    return path


@pytest.mark.parametrize("kwargs, message", [
    ({}, "message 0 on /ipb/joint_states is not a valid sensor_msgs/msg/JointState"),
    ({"schema": None}, "holds cdr messages with no schema"),
    ({"encoding": "protobuf", "schema": ("x.Pose", "protobuf", b"\x0a")}, "holds protobuf messages"),
    ({"encoding": "json", "schema": ("x", "jsonschema", b"{}")}, "holds json messages"),
    ({"topic": "/ipb/motor/voltage"}, "holds sensor_msgs/msg/JointState messages; the contract says"),
])
def test_undecodable_or_foreign_messages_are_one_bag_error(tmp_path, kwargs, message):
    path = _raw(tmp_path / "x.mcap", **kwargs)
    with pytest.raises(bag.BagError, match=message) as err:
        bag.read_bag(path)
    assert "\n" not in str(err.value)


def _states(path, stamp=lambda k: 1.0 + k * 0.01, position=lambda k: [0.0, 0.1], volts=0.0, n=50,
            names=("cart", "pendulum")):
    with bag.BagWriter(path) as out:
        for k in range(n):
            sec, nsec = divmod(int(round(stamp(k) * 1e9)), 1_000_000_000)
            out.write("/ipb/joint_states", "sensor_msgs/msg/JointState",
                      {"header": {"stamp": {"sec": sec, "nanosec": nsec}, "frame_id": ""}, "name": list(names),
                       "position": position(k), "velocity": [], "effort": []}, 10**9 + k * 10**7)
            out.write_float64("/ipb/motor/voltage", 1.0 + k * 0.01, volts)
    return path


@pytest.mark.parametrize("kwargs, message", [
    ({"stamp": lambda k: -1.0 + k * 0.01}, "stamp -1 s of sample 0 is negative"),
    ({"stamp": lambda k: 5.0}, "all 50 stamps are equal"),
    ({"stamp": lambda k: 1.0 + k * 0.01 + (1e6 if k >= 25 else 0)}, "the stamps jump by 1e\\+06 s after sample 24"),
    ({"position": lambda k: [1e200, 0.0]}, "position 0 of sample 0 is 1e\\+200, beyond"),
    ({"names": ("pendulum",), "position": lambda k: [0.1]}, "lacks joints"),
])
def test_impossible_joint_samples_are_refused(tmp_path, kwargs, message):
    path = _states(tmp_path / "x.mcap", **kwargs)
    with pytest.raises(bag.BagError, match=message):
        bag.read_joint_states(path)


def test_a_jump_within_the_step_budget_is_kept(tmp_path):
    # 50 samples may span 20 * 50 + 1000 median steps: a 10 s pause at 10 ms steps is 1000 steps
    path = _states(tmp_path / "x.mcap", stamp=lambda k: 1.0 + k * 0.01 + (10.0 if k >= 25 else 0))
    assert bag.read_joint_states(path)[0].size == 50


def test_a_huge_contract_voltage_is_refused_and_a_float64_topic_read_as_joint_states_too(tmp_path):
    path = _states(tmp_path / "x.mcap", volts=1e300)
    with pytest.raises(bag.BagError, match="message 0 on /ipb/motor/voltage is 1e\\+300"):
        bag.read_float64(path)
    path = _states(tmp_path / "y.mcap")
    with pytest.raises(bag.BagError, match="message 0 is a Float64, not a sensor_msgs/JointState"):
        bag.read_joint_states(path, "/ipb/motor/voltage")


def test_a_fifo_is_refused_before_it_is_opened(tmp_path):
    import os

    os.mkfifo(tmp_path / "x.mcap")
    with pytest.raises(bag.BagError, match="a FIFO"):
        bag.topics(tmp_path / "x.mcap")
    with pytest.raises(bag.BagError, match="a FIFO"):
        bag.recover(tmp_path / "x.mcap", tmp_path / "y.mcap")
    assert not (tmp_path / "y.mcap").exists()


def test_a_foreign_channel_beside_the_wanted_topics_is_skipped_unread(tmp_path):
    from mcap.writer import Writer

    path = tmp_path / "mixed.mcap"
    _states(tmp_path / "ros.mcap")
    with open(path, "wb") as fh:  # the ROS bag's messages plus a protobuf channel
        w = Writer(fh)
        w.start(profile="ros2", library="test")
        ids = {}
        for topic, mtype, log_ns, data in bag.iter_raw(tmp_path / "ros.mcap"):
            if topic not in ids:
                sid = w.register_schema(mtype, "ros2msg", bag.full_definition(mtype).encode())
                ids[topic] = w.register_channel(topic, "cdr", sid)
            w.add_message(ids[topic], log_time=log_ns, data=data, publish_time=log_ns)
        foreign = w.register_channel("/camera/pose", "protobuf", w.register_schema("x.Pose", "protobuf", b"\x0a"))
        w.add_message(foreign, log_time=10**9, data=b"\x08\x01", publish_time=10**9)
        w.finish()
    assert bag.read_joint_states(path)[0].size == 50
    with pytest.raises(bag.BagError, match="/camera/pose holds protobuf messages"):
        bag.read_bag(path)
