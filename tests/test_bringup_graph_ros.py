"""Real multi-process graphs over loopback DDS: plant <-> controller, recorder, sockets."""
import os
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import HIL_REALTIME, ipb_command, non_loopback_sockets, spin_until
from ipb_msgs import bag
from ipb_bringup.delivery import compare_stamps, read_stats
from ipb_bringup.graph import Graph, NodeSpec

pytestmark = pytest.mark.ros

PLANT = NodeSpec("ipb_sim", "plant", {"rig": "thesis", "initial_state": [0.0, 0.5, 0.0, 0.0]})
STEP = NodeSpec("ipb_control", "controller", {
    "rig": "thesis", "controller": "profile", "profile.kind": "step", "profile.amplitude": 6.0,
    "deviation_cutoff_deg": 360.0})


def test_plant_and_controller_exchange_messages_over_dds(ros_node):
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64
    from ipb_msgs import qos

    states, volts = [], []
    ros_node.create_subscription(JointState, "/ipb/joint_states",
                                 lambda m: states.append((m.position[0], m.position[1])), qos.SENSOR)
    ros_node.create_subscription(Float64, "/ipb/motor/voltage", lambda m: volts.append(m.data), qos.COMMAND)
    with Graph([PLANT, STEP]) as graph:
        assert spin_until(ros_node, lambda: len(states) > 1000 and len(volts) > 500, timeout=40.0), \
            f"got {len(states)} states, {len(volts)} commands; exited: {graph.failed()}"
        bad = non_loopback_sockets(graph.pids + [os.getpid()])
        n_sockets = sum(len(__import__("psutil").Process(p).net_connections("inet")) for p in graph.pids)
    assert bad == [], f"sockets off loopback: {bad}"
    assert n_sockets > 0  # the check looked at real DDS sockets
    assert max(volts) == pytest.approx(6.0)
    # the plant obeyed the controller: +6 V drives the cart to +x
    xs = np.array(states)[:, 0]
    assert xs[-1] > xs[0] + 1e-3
    # and the pendulum swings (theta changes), in the contract's radians
    assert np.ptp(np.array(states)[:, 1]) > 0.1


def test_recorder_writes_a_rosbag2_bag_and_survives_sigkill(tmp_path, ros_env):
    from rosbags.highlevel import AnyReader

    good, killed = tmp_path / "good.mcap", tmp_path / "killed.mcap"
    plant = NodeSpec("ipb_sim", "plant", {"rig": "thesis", "initial_state": [0.0, 0.5, 0.0, 0.0]})
    graph = Graph([plant, NodeSpec("ipb_bringup", "recorder", {"output": str(good)}),
                   NodeSpec("ipb_bringup", "recorder", {"output": str(killed)})]).start()
    try:
        deadline = time.monotonic() + 40
        while time.monotonic() < deadline and (not killed.exists() or killed.stat().st_size < 300_000):
            time.sleep(0.2)
        os.kill(graph.procs[2][1].pid, signal.SIGKILL)
        time.sleep(0.5)
    finally:
        codes = graph.stop()
    assert codes["recorder"] in (0, -signal.SIGKILL)
    with AnyReader([Path(good)]) as r:
        topics = {c.topic for c in r.connections}
        n = sum(1 for c, _, _ in r.messages(connections=[c for c in r.connections if c.topic == "/ipb/joint_states"]))
    assert {"/ipb/joint_states", "/ipb/sim/true_joint_states", "/ipb/limit/left"} <= topics
    assert n > 500
    with pytest.raises(bag.BagError):
        bag.read_joint_states(killed)  # no summary, torn last chunk
    proc = ipb_command("bag", "recover", str(killed), str(tmp_path / "fixed.mcap"), env=ros_env)
    assert proc.returncode == 0, proc.stderr
    t, pos, _ = bag.read_joint_states(tmp_path / "fixed.mcap")
    # lost at most the last 64 KiB chunk (~250 JointStates at ~250 B each)
    assert len(t) > 300 and np.all(np.diff(t) > 0)


def test_bringup_sim_runs_the_main_job(tmp_path, ros_env):
    out = tmp_path / "run.mcap"
    proc = ipb_command("bringup", "sim", "--duration", "2", "--record", str(out), "--controller", "zero",
                       "--rig", "thesis", "--hanging", "30", env=ros_env, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "t=" in proc.stdout and "Summary:" in proc.stdout
    t, pos, _ = bag.read_joint_states(out)
    assert pos[0, 1] == pytest.approx(np.radians(30.0), abs=0.01)  # the run starts at its start
    # lockstep by default: 2 s of sim time at 500 Hz whatever the load, each sample answered,
    # and every sample the plant published is in the bag or counted lost in the summary
    assert t[-1] - t[0] >= 2.0 - 0.01 and "x real time" in proc.stdout
    plant = read_stats(str(tmp_path / "run_logs"))["plant"]
    c = compare_stamps(plant["stamps"], t)
    assert c["sent"] == plant["samples_published"] >= 1000 and c["before_recording"] == 0
    assert f"plant -> recorder (JointStates): {c['lost']} of {c['sent']} lost" in proc.stdout
    assert plant["commands_received"] >= plant["samples_published"] - 1 - plant["lockstep_timeouts"]


def test_default_main_job_holds_the_pendulum_up(tmp_path, ros_env):
    """README command 1's defaults: LQR on the upgraded rig from 5° stays within the cutoff."""
    out = tmp_path / "lqr.mcap"
    proc = ipb_command("bringup", "sim", "--duration", "4", "--record", str(out), "--quiet",
                       env=ros_env, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    t, pos, _ = bag.read_joint_states(out)
    dev = np.degrees(np.abs(np.remainder(pos[:, 1], 2 * np.pi) - np.pi))
    assert dev[0] == pytest.approx(5.0, abs=0.05)
    # Paced to the wall clock: a VM stall of ~0.1 s (this machine has them) can knock it back
    # to ~3 deg for a moment; held up means it never passes 10 deg and ends near upright.
    assert dev.max() < 10.0 and np.all(dev[t > t[-1] - 0.5] < 2.0)


def test_bringup_vision_then_compare_finds_the_injected_lag(tmp_path, ros_env):
    import json

    out = tmp_path / "vis.mcap"
    proc = ipb_command("bringup", "sim", "--vision", "--camera-lag", "0.05", "--controller", "zero",
                       "--rig", "thesis", "--hanging", "25", "--duration", "8", "--record", str(out),
                       "--quiet", env=ros_env, timeout=180)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    counts = bag.topics(out)
    assert counts.get("/ipb/vision/joint_states", 0) >= 5
    assert "/ipb/camera/image_raw" not in counts  # images are not recorded unless asked
    report = tmp_path / "report"
    proc = ipb_command("compare", str(out), "--json", str(tmp_path / "c.json"), "--report", str(report),
                       env=ros_env)
    assert proc.returncode == 0, proc.stderr
    result = json.loads((tmp_path / "c.json").read_text())
    assert abs(result["lag_s"]["used"] - 0.05) < 1.0 / 60.0  # within one frame at 60 fps
    assert list(report.glob("*.html")) and list(report.glob("*.png"))


def test_bringup_hil_stabilises_the_upgraded_rig_through_the_serial_link(tmp_path, ros_env):
    """Emulated firmware on a pty -> DAQ bridge -> LQR -> bridge -> firmware, from 5°."""
    out = tmp_path / "hil.mcap"
    proc = ipb_command("bringup", "hil", "--duration", "5", "--record", str(out), "--quiet", *HIL_REALTIME,
                       env=ros_env, timeout=180)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "emulator exit 0, bridge exit 0" in proc.stdout
    t, pos, _ = bag.read_joint_states(out)
    assert np.all(np.diff(t) > 0)
    # every frame the emulator sent reached the bridge, every JointState it published the bag,
    # or the summary counts the loss (the stamps' spacing is the machine's business: on a
    # loaded machine the emulated firmware runs slower than real time, and says so)
    stats = read_stats(str(tmp_path / "hil_logs"))
    emu, bridge = stats["emulator"], stats["bridge"]
    assert emu["sent"] >= 1000 * 5  # 1 kHz for 5 s (or longer, if the emulator slipped)
    assert f"serial link: {bridge['frames_lost']} frames lost in the sequence" in proc.stdout
    c = compare_stamps(bridge["stamps"], t)  # what the summary must have counted
    assert f"bridge -> recorder (JointStates): {c['lost']} of {c['sent'] - c['before_recording']} lost" \
        in proc.stdout, proc.stdout
    # the recorder keeps up (a 10 000-sample queue), and at the stop takes what the bridge sent last
    assert c["lost"] <= 0.05 * (c["sent"] - c["before_recording"])
    assert bridge["commands_received"] > 0 and "x real time" in proc.stdout
    dev = np.degrees(np.abs(np.remainder(pos[:, 1], 2 * np.pi) - np.pi))
    assert dev[0] == pytest.approx(5.0, abs=0.05)
    assert dev.max() < 10.0 and np.all(dev[t > t[-1] - 1.0] < 3.0)


def test_a_hil_run_in_which_no_command_arrives_fails(tmp_path, ros_env):
    """Issue 11: an 8 s run delivered 0 commands and exited 0; now it is an error, said once."""
    out = tmp_path / "silent.mcap"
    proc = ipb_command("bringup", "hil", "--duration", "2", "--start-timeout", "6", "--record", str(out),
                       "--quiet", "--param", "controller:wait_for_calibration=true", env=ros_env,
                       timeout=180)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    errors = [line for line in proc.stderr.splitlines() if line.startswith("ipb bringup: error:")]
    assert len(errors) == 1 and "no command on /ipb/motor/voltage" in errors[0], proc.stderr
    assert "Summary:" in proc.stdout  # the bag is still summarised
    assert "Traceback" not in proc.stderr and "RCLError" not in (tmp_path / "silent_logs" / "bridge.log").read_text()


@pytest.mark.slow  # ~35 s: two slow seeks across the track
def test_calibration_homes_through_the_daq_latch(tmp_path, ros_env, ros_node):
    """Emulated firmware latches and brakes at each switch; homing clears the latch and goes on."""
    import json

    from std_msgs.msg import String
    from ipb_msgs import qos

    results = []
    ros_node.create_subscription(String, "/ipb/calibration/result",
                                 lambda m: results.append(json.loads(m.data)), qos.LATCHED)
    link = str(tmp_path / "daq")
    nodes = [NodeSpec("ipb_sim", "emulator", {"link": link, "rig": "upgraded",
                                              "initial_state": [0.3, 0.0, 0.0, 0.0]}),
             NodeSpec("ipb_daq", "bridge", {"port": link, "rig": "upgraded", "reconnect_period": 0.2}),
             NodeSpec("ipb_control", "calibration", {"rig": "upgraded"})]
    with Graph(nodes, log_dir=str(tmp_path / "logs")):
        assert spin_until(ros_node, lambda: results, timeout=90.0), \
            (tmp_path / "logs" / "calibration.log").read_text()
    assert results[0]["track_length_m"] == pytest.approx(1.48, abs=0.005)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("spec", [NodeSpec("ipb_vision", "tracker", {"source": "topic"}),
                                  NodeSpec("ipb_control", "controller", {"controller": "lqr", "rig": "thesis"})],
                         ids=["tracker", "controller"])
def test_a_stop_signal_ends_a_node_cleanly(spec, sig, tmp_path):
    """SIGINT or SIGTERM alone ends a node with exit code 0 and no traceback, not by escalation."""
    graph = Graph([spec], log_dir=str(tmp_path)).start()
    log = tmp_path / f"{spec.executable}.log"
    end = time.monotonic() + 60
    while time.monotonic() < end and "[INFO]" not in log.read_text():  # built and spinning
        time.sleep(0.1)
    assert graph.failed() == []
    os.killpg(graph.pids[0], sig)
    codes = graph.stop()
    assert codes == {spec.executable: 0} and graph.killed == []
    assert "Traceback" not in log.read_text()


def test_plant_publishes_sim_clock(ros_node):
    from rosgraph_msgs.msg import Clock

    ticks = []
    ros_node.create_subscription(Clock, "/clock",
                                 lambda m: ticks.append(m.clock.sec + m.clock.nanosec * 1e-9), 10)
    with Graph([NodeSpec("ipb_sim", "plant", {"publish_clock": True})]):
        assert spin_until(ros_node, lambda: len(ticks) >= 50, timeout=30.0)
    # simulated time from 0 in whole 2 ms samples
    steps = np.round(np.array(ticks) / 0.002, 6)
    assert ticks[0] < 60.0 and np.all(steps == np.round(steps)) and np.all(np.diff(ticks) > 0)


def _lockstep_run(tmp_path, name, ros_env):
    out = tmp_path / f"{name}.mcap"
    proc = ipb_command("bringup", "sim", "--lockstep", "--theta0", "8", "--duration", "1.5",
                       "--record", str(out), "--quiet", env=ros_env, timeout=180)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return bag.read_joint_states(out), bag.read_float64(out, "/ipb/motor/voltage")


def test_lockstep_runs_answer_every_sample_and_repeat_exactly(tmp_path, ros_env):
    """--lockstep: one command per sample on sim time, so two runs record the same trajectory."""
    (t1, pos1, _), (tu1, u1) = _lockstep_run(tmp_path, "a", ros_env)
    (t2, pos2, _), (tu2, u2) = _lockstep_run(tmp_path, "b", ros_env)
    assert t1[0] < 0.01 and t1[-1] >= 1.5 - 0.01  # sim time from 0, --duration of it
    k1, k2 = np.round(t1 / 0.002).astype(int), np.round(t2 / 0.002).astype(int)
    np.testing.assert_allclose(t1, 0.002 * k1, atol=1e-9)  # whole samples of sim time
    assert np.all(np.diff(k1) >= 1) and len(t1) > 0.95 * (k1[-1] - k1[0] + 1)
    assert abs(len(u1) - len(t1)) <= 0.05 * len(t1)  # one command per sample
    # compare at the sample times both bags hold (best-effort samples may miss the recorder)
    common, i1, i2 = np.intersect1d(k1, k2, return_indices=True)
    assert len(common) > 0.95 * len(t1)
    np.testing.assert_array_equal(pos1[i1], pos2[i2])
