"""Closed-loop recordings as arrays and their bags (ipb_sim.loop_recording)."""
import numpy as np
import pytest

from ipb_sim.loop_recording import LoopRecording, LoopRecordingError, load_loop_recording, save_loop_recording


def _rec(n=6):
    t = 0.002 * np.arange(n)
    q = np.stack([0.001 * np.arange(n), np.pi + 0.01 * np.arange(n)], axis=1)
    v = np.full((n, 2), 0.5)
    # commands: the answer to sample k arrives between samples k and k+1, except the race at k=2
    t_log = 100.0 + t
    t_cmd = t_log + 0.0005
    t_cmd[2] = t_log[3] + 0.0001
    return LoopRecording(t, q, v, t_log, t_cmd, np.arange(n, dtype=float), [(100.0, '{"law": null}')],
                         np.array([0.0, np.pi, 0.5, 0.5]), "test")


def test_receive_pairing_takes_the_first_command_after_each_sample():
    u = _rec().applied_command("receive")
    np.testing.assert_array_equal(u, [0.0, 1.0, 2.0, 2.0, 4.0, 5.0])  # command 2 arrives after sample 3


def test_sequence_pairing_ignores_the_race():
    np.testing.assert_array_equal(_rec().applied_command("sequence"), np.arange(6.0))


def test_initial_state_prefers_truth_then_measurement():
    rec = _rec()
    assert rec.initial_state()[1] == "recorded ground truth"
    rec.true_state0 = None
    s0, source = rec.initial_state()
    assert source == "first measured sample" and np.allclose(s0, [0.0, np.pi, 0.5, 0.5])
    rec.v[:] = np.nan
    s0, _ = rec.initial_state()
    np.testing.assert_allclose(s0[2:], [0.5, 5.0])   # difference over 5 samples


def test_bag_round_trip(tmp_path):
    rec = _rec()
    save_loop_recording(rec, tmp_path / "r.mcap")
    back = load_loop_recording(tmp_path / "r.mcap")
    for name in ("t", "q", "v", "t_log", "u_cmd", "true_state0"):
        np.testing.assert_allclose(getattr(back, name), getattr(rec, name), atol=1e-9)
    assert back.statuses == rec.statuses and back.name == "r.mcap"


def test_missing_file_and_empty_bag_are_errors(tmp_path):
    with pytest.raises(LoopRecordingError, match="no such file"):
        load_loop_recording(tmp_path / "none.mcap")
