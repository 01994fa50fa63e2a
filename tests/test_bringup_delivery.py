"""ipb_bringup.delivery: every node's counts side by side, each loss counted and placed."""
import json

import numpy as np
import pytest

from array import array

from ipb_bringup.delivery import delivery_report, read_stats, stats_path
from ipb_msgs.stamps import write_stamps

PLANT = {"samples_published": 5000, "commands_received": 4990, "realtime_factor": 0.62,
         "sim_time_s": 10.0, "slips": 3, "slipped_wall_s": 6.1, "late_samples": 40,
         "stale_command_samples": 2, "lockstep_timeouts": 0, "lockstep": True}
EMULATOR = {"sent": 10000, "slips": 2, "slipped_s": 0.5, "realtime_factor": 0.95, "commands": 4000,
            "dropped_bytes": 0}
BRIDGE = {"joint_states_published": 9990, "commands_received": 4100, "commands_sent": 4500,
          "frames_ok": 9990, "frames_lost": 0, "watchdog_trips_while_commanding": 1}


def test_sim_run_reports_speed_and_the_lost_samples():
    text, facts = delivery_report({"plant": PLANT, "recorder": {"topics": {
        "/ipb/joint_states": 4880, "/ipb/motor/voltage": 4990}}})
    assert "Ran at 0.62x real time" in text
    assert "plant -> recorder (JointStates): 120 of 5000 lost (2.4 %)" in text
    assert "40 left late" in text and "2 samples got 0 V" in text
    assert facts["realtime_factor"] == 0.62


def test_hil_run_places_the_loss_on_the_serial_link_and_before_the_recorder():
    sent = np.round(np.arange(0.998, 1.0105, 0.001), 6)  # 0.998 .. 1.010
    recorded = [t for t in sent if t >= 1.0 and not 1.003 <= t <= 1.005 and t != 1.008]
    bridge = dict(BRIDGE, stamps=sent)
    text, facts = delivery_report({"emulator": EMULATOR, "bridge": bridge,
                                   "recorder": {"topics": {"/ipb/joint_states": len(recorded)}}},
                                  recorded_stamps=recorded)
    assert "serial link: 0 frames lost in the sequence, 10 sent while the bridge had the port closed" in text
    # 1.003-1.005 (3 samples, 2 ms from first to last) and 1.008 missing; 1.000 recorded first
    assert "bridge -> recorder (JointStates): 4 of 11 lost in 2 gaps (longest 2 ms, 0.003 s after" in text
    assert "2 published before the recorder subscribed" in text
    assert facts["joint_states"]["lost"] == 4 and facts["joint_states"]["duplicate_stamps"] == 0
    assert facts["joint_states"]["longest_gap_at_s"] == pytest.approx(0.003)
    assert "watchdog tripped while commanding in 1 reports" in text
    assert "Ran at 0.95x real time (the emulated firmware clock)" in text
    text, _ = delivery_report({"bridge": dict(BRIDGE, stamps=np.concatenate([sent, sent[-2:]])),
                               "recorder": {"topics": {}}}, recorded_stamps=recorded)
    assert "2 published with a stamp an earlier one had" in text


def test_without_node_counts_the_monitor_measures_the_speed():
    text, facts = delivery_report({}, wall_s=10.0, sim_s=6.1)
    assert facts["realtime_factor"] == pytest.approx(0.61)
    assert "6.10 s of sample time in 10.00 s" in text


def test_stats_files_are_read_from_the_log_dir(tmp_path):
    (tmp_path / "plant.stats.json").write_text(json.dumps(PLANT))
    (tmp_path / "bridge.stats.json").write_text("{not json")
    write_stamps(str(tmp_path / "plant.stats.json"), array("d", [0.002, 0.004]))
    stats = read_stats(str(tmp_path))
    assert list(stats) == ["plant"] and stats["plant"]["stamps"].tolist() == [0.002, 0.004]
    assert stats_path(str(tmp_path), "recorder").endswith("recorder.stats.json")
