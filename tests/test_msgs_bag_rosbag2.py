"""rosbag2 bag directories (metadata.yaml + split MCAP files), summary counts and offered QoS.

The directories are written by rosbags' rosbag2 writer (an implementation independent of
ours); a split bag is two rosbags-written halves under one ``metadata.yaml`` that lists both
files in order, as ``ros2 bag record --max-bag-size`` leaves it.
"""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from ipb_msgs import bag, contract

rosbags = pytest.importorskip("rosbags")
from rosbags.rosbag2 import StoragePlugin, Writer  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

STORE = get_typestore(Stores.ROS2_JAZZY)
RATE = 100.0


def _write_half(path, k0, k1):
    """Contract JointStates k0..k1-1 at RATE Hz, a voltage each sample, one latched limit switch."""
    JointState = STORE.types["sensor_msgs/msg/JointState"]
    Header = STORE.types["std_msgs/msg/Header"]
    Time = STORE.types["builtin_interfaces/msg/Time"]
    Float64 = STORE.types["std_msgs/msg/Float64"]
    Bool = STORE.types["std_msgs/msg/Bool"]
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as w:
        js = w.add_connection(contract.JOINT_STATES, "sensor_msgs/msg/JointState", typestore=STORE)
        volt = w.add_connection(contract.MOTOR_VOLTAGE, "std_msgs/msg/Float64", typestore=STORE)
        left = w.add_connection(contract.LIMIT_LEFT, "std_msgs/msg/Bool", typestore=STORE)
        for k in range(k0, k1):
            t_ns = 1_700_000_000_000_000_000 + int(k * 1e9 / RATE)
            stamp = Time(sec=t_ns // 1_000_000_000, nanosec=t_ns % 1_000_000_000)
            msg = JointState(header=Header(stamp=stamp, frame_id=""), name=["cart", "pendulum"],
                             position=np.array([0.001 * k, math.pi + 0.01 * math.sin(k / 10)]),
                             velocity=np.array([], dtype=np.float64), effort=np.array([], dtype=np.float64))
            w.write(js, t_ns, STORE.serialize_cdr(msg, "sensor_msgs/msg/JointState"))
            w.write(volt, t_ns + 1000, STORE.serialize_cdr(Float64(data=0.5 * math.sin(k / 7)),
                                                           "std_msgs/msg/Float64"))
            if k == k0:
                w.write(left, t_ns, STORE.serialize_cdr(Bool(data=False), "std_msgs/msg/Bool"))


@pytest.fixture(scope="module")
def split_bag(tmp_path_factory):
    """A rosbag2 directory of two MCAP files (samples 0..249, 250..499)."""
    root = tmp_path_factory.mktemp("rosbag2")
    halves = [root / "a", root / "b"]
    _write_half(halves[0], 0, 250)
    _write_half(halves[1], 250, 500)
    out = root / "run"
    out.mkdir()
    infos = []
    for i, half in enumerate(halves):
        (mcap,) = half.glob("*.mcap")
        mcap.rename(out / f"run_{i}.mcap")
        infos.append(yaml.safe_load((half / "metadata.yaml").read_text())["rosbag2_bagfile_information"])
    meta = dict(infos[0])
    meta["relative_file_paths"] = ["run_0.mcap", "run_1.mcap"]
    meta["files"] = [dict(info["files"][0], path=f"run_{i}.mcap") for i, info in enumerate(infos)]
    meta["message_count"] = sum(info["message_count"] for info in infos)
    (out / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": meta}))
    return out


def test_storage_files_in_metadata_order(split_bag):
    assert [p.name for p in bag.storage_files(split_bag)] == ["run_0.mcap", "run_1.mcap"]


def test_split_directory_counts_are_the_sum_of_both_files(split_bag):
    counts = bag.topics(split_bag)
    assert counts == {contract.JOINT_STATES: 500, contract.MOTOR_VOLTAGE: 500, contract.LIMIT_LEFT: 2}


def test_split_directory_reads_whole_and_in_order(split_bag):
    t, pos, _ = bag.read_joint_states(split_bag)
    assert len(t) == 500
    assert np.all(np.diff(t) > 0)
    assert pos[:, 0] == pytest.approx(0.001 * np.arange(500))
    log_times = [log_ns for topic, _, log_ns, _ in bag.iter_raw(split_bag) if topic == contract.JOINT_STATES]
    assert log_times == sorted(log_times)


def test_directory_without_metadata_is_a_bag_error(tmp_path):
    with pytest.raises(bag.BagError, match="metadata.yaml"):
        bag.topics(tmp_path)


def test_sqlite_storage_is_refused_with_a_reason(tmp_path):
    (tmp_path / "metadata.yaml").write_text(yaml.safe_dump({"rosbag2_bagfile_information": {
        "storage_identifier": "sqlite3", "relative_file_paths": ["x.db3"]}}))
    with pytest.raises(bag.BagError, match="sqlite3"):
        bag.topics(tmp_path)


def _ipb(*args):
    return subprocess.run([sys.executable, "-m", "ipb_bringup.cli", *map(str, args)],
                          capture_output=True, text=True, timeout=120)


def test_bag_info_on_a_directory(split_bag):
    res = _ipb("bag", "info", split_bag)
    assert res.returncode == 0, res.stderr
    assert f"{contract.JOINT_STATES}" in res.stdout and " 500" in res.stdout


def test_kpi_on_a_directory(split_bag, tmp_path):
    res = _ipb("kpi", split_bag, "--json", tmp_path / "k.json")
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "k.json").stat().st_size > 0


def test_diagnose_reads_a_directory(split_bag):
    from ipb_sim.diagnose.data import load_bag_recording

    rec = load_bag_recording(split_bag)
    assert rec.t[-1] - rec.t[0] == pytest.approx(4.99, abs=0.02)


def test_simulate_from_a_directory(split_bag, tmp_path):
    res = _ipb("simulate", "--rig", "thesis", "--input", split_bag, "--out", tmp_path / "sim.mcap")
    assert res.returncode == 0, res.stderr
    assert bag.topics(tmp_path / "sim.mcap")[contract.JOINT_STATES] > 100


def test_counts_come_from_the_summary_not_from_decoding(tmp_path, monkeypatch):
    path = tmp_path / "r.mcap"
    with bag.BagWriter(path) as w:
        for k in range(50):
            w.write_float64(contract.MOTOR_VOLTAGE, k * 0.01, k)
    def no_scan(*_a, **_k):
        raise AssertionError("topics() read the messages")

    monkeypatch.setattr(bag, "_file_messages", no_scan)
    monkeypatch.setattr(bag, "_iter_decoded", no_scan)
    assert bag.topics(path) == {contract.MOTOR_VOLTAGE: 50}


def test_each_topic_keeps_its_offered_qos(tmp_path):
    path = tmp_path / "q.mcap"
    latched = [{"history": "keep_last", "depth": 1, "reliability": "reliable",
                "durability": "transient_local"}]
    with bag.BagWriter(path) as w:
        w.write_bool(contract.LIMIT_LEFT, 0.0, False)
        w.write_joint_state(contract.JOINT_STATES, 0.0, [0.0, 0.0])
        w.write_raw("/ipb/other", "std_msgs/msg/Float64", b"\x00\x01\x00\x00" + bytes(8), 1, qos=latched)
    offered = bag.topic_qos(path)
    assert offered[contract.LIMIT_LEFT][0]["durability"] == "transient_local"
    assert offered[contract.JOINT_STATES][0]["reliability"] == "best_effort"
    assert offered["/ipb/other"] == latched
    fixed = tmp_path / "fixed.mcap"
    bag.recover(path, fixed)
    assert bag.topic_qos(fixed) == offered


def test_replay_qos_follows_what_was_offered():
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    from ipb_msgs import qos

    latched = {"history": "keep_last", "depth": 1, "reliability": "reliable", "durability": "transient_local"}
    volatile = dict(latched, durability="volatile")
    best = dict(volatile, reliability="best_effort", depth=10)
    assert qos.for_replay([latched]).durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert qos.for_replay([latched, volatile]).durability == DurabilityPolicy.VOLATILE
    assert qos.for_replay([volatile, best]).reliability == ReliabilityPolicy.BEST_EFFORT
    assert qos.for_replay([best]).depth == 10
    assert qos.describe(qos.LATCHED) == latched


def test_no_private_library_module_is_imported():
    src = Path(bag.__file__).read_text() + Path(bag.__file__).with_name("msgdef.py").read_text()
    assert "mcap_ros2._" not in src and "AMENT_PREFIX_PATH" not in src
