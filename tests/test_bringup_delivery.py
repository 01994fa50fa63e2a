"""ipb_bringup.delivery: every node's counts side by side, each loss counted and placed."""
import json

import pytest

from ipb_bringup.delivery import delivery_report, read_stats, stats_path

PLANT = {"samples_published": 5000, "commands_received": 4990, "realtime_factor": 0.62,
         "sim_time_s": 10.0, "slips": 3, "slipped_wall_s": 6.1, "late_samples": 40,
         "stale_command_samples": 2, "lockstep_timeouts": 0, "lockstep": True}
EMULATOR = {"sent": 10000, "slips": 2, "slipped_s": 0.5, "realtime_factor": 0.95, "commands": 4000,
            "dropped_bytes": 0}
BRIDGE = {"joint_states_published": 9990, "counted": 5, "counted_from_stamp": 10.001,
          "counted_to_stamp": 10.005, "commands_received": 4100, "commands_sent": 4500,
          "frames_ok": 9990, "frames_lost": 0, "watchdog_trips_while_commanding": 1}


def test_sim_run_reports_speed_and_the_lost_samples():
    text, facts = delivery_report({"plant": PLANT, "recorder": {"topics": {
        "/ipb/joint_states": 4880, "/ipb/motor/voltage": 4990}}})
    assert "Ran at 0.62x real time" in text
    assert "plant -> recorder (JointStates): 120 of 5000 lost (2.4 %)" in text
    assert "40 left late" in text and "2 samples got 0 V" in text
    assert facts["realtime_factor"] == 0.62


def test_hil_run_places_the_loss_on_the_serial_link_and_before_the_recorder():
    stamps = [10.0, 10.001, 10.002, 10.004, 10.005, 10.006]  # 10.003 missing; 10.0/10.006 outside
    text, facts = delivery_report({"emulator": EMULATOR, "bridge": BRIDGE,
                                   "recorder": {"topics": {"/ipb/joint_states": 6}}},
                                  recorded_stamps=stamps)
    assert "serial link: 0 frames lost in the sequence, 10 sent while the bridge had the port closed" in text
    assert "bridge -> recorder (JointStates): 1 of 5 lost (20.0 %)" in text
    assert facts["joint_states_lost"] == 1
    assert "watchdog tripped while commanding in 1 reports" in text
    assert "Ran at 0.95x real time" in text


def test_without_node_counts_the_monitor_measures_the_speed():
    text, facts = delivery_report({}, wall_s=10.0, sim_s=6.1)
    assert facts["realtime_factor"] == pytest.approx(0.61)
    assert "6.10 s of sample time in 10.00 s" in text


def test_stats_files_are_read_from_the_log_dir(tmp_path):
    (tmp_path / "plant.stats.json").write_text(json.dumps(PLANT))
    (tmp_path / "bridge.stats.json").write_text("{not json")
    assert read_stats(str(tmp_path)) == {"plant": PLANT}
    assert stats_path(str(tmp_path), "recorder").endswith("recorder.stats.json")
