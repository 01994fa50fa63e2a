"""Closed-loop replay of a recording's own law (ipb_control.replay)."""
import json

import numpy as np
import pytest

from ipb_control.closed_loop import run_closed_loop
from ipb_control.excitation import Excitation
from ipb_control.replay import (NoLawError, closed_loop_replay, estimate_delay, recording_from_run,
                                resolve_laws)
from ipb_sim.loop_recording import LoopRecording
from ipb_msgs.rig import load_rig
from ipb_sim.sensors import Encoders

RIG = load_rig("upgraded")


def counts(rig):
    """One encoder count [m, rad] of ``rig`` (quantise a ramp and take the smallest step)."""
    enc = Encoders(rig)
    ramp = np.stack([np.linspace(0, 0.01, 20001), np.linspace(0, 0.1, 20001)], axis=1)
    steps = np.abs(np.diff(enc.quantize(ramp), axis=0))
    return np.array([steps[steps[:, j] > 0, j].min() for j in range(2)])


def _run(controller="lqr", params=None, delay=0, duration=3.0, excitation=True):
    ex = Excitation(levels=[0.05, -0.05], hold=1.0, dither=1.0, dither_hold=0.02, seed=7) \
        if excitation else None
    return run_closed_loop(RIG, controller, params or {}, theta0_deg=3.0, duration=duration,
                           excitation=ex, stop_on_trip=False, command_delay=delay)


@pytest.fixture(scope="module")
def lqr_run():
    return _run()


@pytest.mark.parametrize("controller", ["lqr", "pid"])
def test_known_law_reproduces_the_in_process_run_to_the_encoder_resolution(controller, lqr_run):
    run = lqr_run if controller == "lqr" else _run("pid")
    assert np.ptp(run.measured[:, 0]) > 0.03          # the set-point steps moved the cart
    tr = closed_loop_replay(recording_from_run(run), RIG)
    res = counts(RIG)
    assert np.all(np.abs(tr.q_sim - run.measured) <= res)
    assert tr.command_delay == 0 and tr.law_match_rms < 1e-9
    assert tr.initial_state_source == "recorded ground truth" and tr.trip is None
    np.testing.assert_allclose(tr.u_sim, run.u, atol=1e-9)
    # bit for bit: a last-bit difference (a sample interval fitted from the stamps) grows through
    # the quantised feedback into whole counts over tens of seconds
    np.testing.assert_array_equal(tr.state_sim, run.state)
    assert np.ptp(tr.dither) == 2.0 and set(np.round(tr.x_ref, 9)) == {0.05, -0.05}


def test_the_replay_tells_a_model_from_another(lqr_run):
    tr = closed_loop_replay(recording_from_run(lqr_run), load_rig("upgraded").with_overrides(
        {"pendulum.mass": 1.3 * RIG.pendulum["mass"]}))
    assert tr.rms["x"] > 10 * counts(RIG)[0]


def test_a_late_command_is_measured_and_replayed():
    run = _run(delay=2)
    rec = recording_from_run(run)
    rec.t_cmd_log = rec.t + 2 * 0.002 + 1e-6      # the graph's transport: the motor and recorder see it late
    tr = closed_loop_replay(rec, RIG)
    assert tr.command_delay == 2 and tr.law_match_rms < 1e-9
    assert np.all(np.abs(tr.q_sim - run.measured) <= counts(RIG))


def test_no_law_record_and_none_given_is_a_clear_error(lqr_run):
    rec = recording_from_run(lqr_run)
    rec.statuses = [(0.0, json.dumps({"controller": "lqr", "reason": "ok", "latched": None, "error": ""}))]
    with pytest.raises(NoLawError, match="no law record on /ipb/control/status.*--controller NAME"):
        closed_loop_replay(rec, RIG)


def test_a_law_given_on_the_command_line_replaces_a_missing_record(lqr_run):
    rec = recording_from_run(lqr_run)
    rec.statuses = []
    ex = lqr_run.law_record["excitation"]
    law = resolve_laws(rec, {"controller": "lqr", "params": {}})
    assert law[0].source == "command line"
    law[0].excitation = ex                        # the set-point steps are not in the bag either
    tr = closed_loop_replay(rec, RIG, law)
    assert np.all(np.abs(tr.q_sim - lqr_run.measured) <= counts(RIG)) and tr.law_match_rms < 1e-9


def test_a_wrong_law_shows_in_the_command_match(lqr_run):
    rec = recording_from_run(lqr_run)
    tr = closed_loop_replay(rec, RIG, {"controller": "lqr", "params": {"K": [-30.0, 300.0, -60.0, 40.0]}})
    assert tr.law_source == "command line" and tr.law_match_rms > 0.3


def test_positions_only_recording_uses_the_controllers_velocity_estimate():
    run = _run(excitation=False, duration=1.5)
    rec = recording_from_run(run)
    rec.v = np.full_like(rec.v, np.nan)
    tr = closed_loop_replay(rec, RIG)
    assert not rec.has_velocity and tr.law_match_rms > 0.0      # the law saw other velocities
    assert tr.rms["theta"] < np.radians(1.0)                   # ... and still balances


@pytest.mark.parametrize("shift", [0, 1, 3])
def test_estimate_delay_finds_the_shift(shift):
    rng = np.random.default_rng(shift)
    u = rng.normal(size=300)
    rec = np.concatenate([np.full(shift, np.nan), u])[:300]
    assert estimate_delay(u, rec, 5) == (shift, 0.0)


def test_recording_must_have_increasing_stamps():
    with pytest.raises(ValueError, match="not increasing"):
        LoopRecording([0.0, 0.0, 1.0], np.zeros((3, 2)), np.zeros((3, 2)), [0.0, 1.0, 2.0])


@pytest.mark.slow
def test_forty_seconds_at_500_hz_are_reproduced_bit_for_bit():
    ex = Excitation(levels=[0.08, -0.08], hold=3.0, dither=1.5, dither_hold=0.02, seed=0)
    run = run_closed_loop(RIG, "lqr", {}, theta0_deg=2.0, duration=40.0, excitation=ex, stop_on_trip=False)
    tr = closed_loop_replay(recording_from_run(run), RIG)
    np.testing.assert_array_equal(tr.q_sim, run.measured)
