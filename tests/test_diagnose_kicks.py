"""Tests of ipb_sim.diagnose.kicks (pushes: rate jumps in the angle residual) and of how the
shooting problem starts a segment at each."""
import math

import numpy as np
import pytest

from ipb_sim.diagnose import kicks
from ipb_sim.diagnose.data import Recording
from ipb_sim.diagnose.shooting import _with_kicks

DT = 0.002
T = np.arange(0.0, 10.0, DT)
#: Angle quantisation of a 10 000-count encoder [rad].
STEP = 2 * math.pi / 10000


def _quantised_noise(seed, n=T.size):
    """Residual of a model that fits: the encoder's rounding of a slowly wandering angle."""
    rng = np.random.default_rng(seed)
    true = 0.002 * np.sin(2 * math.pi * 0.7 * T[:n]) + 1e-3 * np.cumsum(rng.normal(0, 0.01, n)) * DT
    return np.round(true / STEP) * STEP - true


@pytest.mark.parametrize("seed, t_kick, jump", [(0, 3.1, 0.5), (1, 6.37, -0.4), (2, 1.002, 0.8)])
def test_a_rate_jump_is_found_at_its_sample_with_its_size(seed, t_kick, jump):
    r = _quantised_noise(seed) + jump * np.maximum(T - t_kick, 0.0)
    found = kicks.rate_jumps(T, r)
    assert len(found) == 1
    assert found[0][0] == pytest.approx(t_kick, abs=1.5 * DT)
    assert found[0][1] == pytest.approx(jump, rel=0.1)


@pytest.mark.parametrize("seed", [3, 4, 5])
def test_noise_alone_has_no_push(seed):
    assert kicks.rate_jumps(T, _quantised_noise(seed)) == []


def test_an_angle_step_is_a_slip_not_a_push():
    r = _quantised_noise(6) + 0.005 * (T >= 4.0)
    assert kicks.rate_jumps(T, r) == []


def test_a_jump_smaller_than_the_absolute_floor_is_not_a_push():
    r = _quantised_noise(7) + 0.6 * kicks.MIN_JUMP_RAD_S * np.maximum(T - 5.0, 0.0)
    assert kicks.rate_jumps(T, r) == []


def test_kinks_at_segment_boundaries_are_skipped():
    # Each shooting segment starts afresh: its residual may kink where it starts.
    b = int(round(2.5 / DT))
    r = _quantised_noise(8) + 0.5 * np.maximum(T - T[b], 0.0)
    assert kicks.rate_jumps(T, r, bounds=[b]) == []
    assert len(kicks.rate_jumps(T, r)) == 1


def test_line_ends_of_a_straight_line_are_exact():
    r = 0.3 + 0.01 * np.arange(200.0)
    ls, le, rs, rb, misfit = kicks._line_ends(r, 10)
    k = np.arange(10, 191)
    np.testing.assert_allclose(ls[k], 0.01)
    np.testing.assert_allclose(rs[k], 0.01)
    np.testing.assert_allclose(le[k], r[k])
    np.testing.assert_allclose(rb[k], r[k])
    np.testing.assert_allclose(misfit[k], 0.0, atol=1e-6)  # cumulative-sum rounding
    assert np.isnan(ls[5]) and np.isnan(rs[195])


def _rec(kick_times=()):
    n = 5001
    t = np.arange(n) * DT
    return Recording(t, np.zeros((n, 2)), np.zeros(n), meta={"kicks": tuple(kick_times)})


def test_a_push_starts_a_segment_and_frees_its_rates():
    bounds = np.array([0, 1000, 2000, 3000, 4000, 5000])
    new, free = _with_kicks(bounds, _rec([3.0]), None, 2.0)  # sample 1500
    np.testing.assert_array_equal(new, [0, 1000, 1500, 2000, 3000, 4000, 5000])
    np.testing.assert_array_equal(free, [False, True, False, False, False])


def test_a_regular_boundary_next_to_a_push_moves_to_it():
    bounds = np.array([0, 1000, 2000, 3000, 4000, 5000])
    new, free = _with_kicks(bounds, _rec([4.1]), None, 2.0)  # sample 2050, 50 from 2000
    np.testing.assert_array_equal(new, [0, 1000, 2050, 3000, 4000, 5000])
    np.testing.assert_array_equal(free, [False, True, False, False])


def test_a_push_at_the_fit_split_frees_the_split_itself():
    bounds = np.array([0, 1000, 2000, 3000, 4000, 5000])
    new, free = _with_kicks(bounds, _rec([6.02]), 3000, 2.0)  # sample 3010, the cut is 3000
    np.testing.assert_array_equal(new, bounds)
    np.testing.assert_array_equal(free, [False, False, True, False])


def test_no_pushes_leave_the_bounds_alone():
    bounds = np.array([0, 2500, 5000])
    new, free = _with_kicks(bounds, _rec(), None, 2.0)
    np.testing.assert_array_equal(new, bounds)
    assert free.tolist() == [False]


@pytest.fixture(scope="module")
def pushed_balancing_run():
    """8 s of the closed-loop suite's push excitation (LQR, kicks at 1.5 and 5.5 s) and its engine."""
    from ipb_control.suite_closed_loop import ClosedLoopCase, simulate_case
    from ipb_msgs.rig import load_rig
    from ipb_sim.diagnose.candidates import Engine
    from ipb_sim.diagnose.data import uniform_recording
    from ipb_sim.diagnose.pipeline import _specs_for
    from ipb_sim.diagnose.refit import quantisation_rms
    rig = load_rig("upgraded")
    case = ClosedLoopCase("push", [{"name": "pendulum_coulomb_friction", "torque": 4e-4}], "push", 7001,
                          duration=8.0)
    stamps, q, t_u, u, _ = simulate_case(case)
    rec = uniform_recording(stamps, q, t_u, u, name="push")
    specs = _specs_for(rig)
    engine = Engine(rig, rec, specs, quantisation_rms(rig), 0.7,
                    model_specs={k: v for k, v in specs.items() if not v.structural})
    return engine, engine.nominal(), quantisation_rms(rig)


def test_the_nominal_refit_finds_the_pushes_and_then_fits_to_the_noise(pushed_balancing_run):
    engine, nominal, noise = pushed_balancing_run
    np.testing.assert_allclose(engine.rec.meta["kicks"], [1.5, 5.5], atol=2.5 * DT)
    assert all(0.3 < abs(j) < 0.9 for j in engine.rec.meta["kick_sizes"])  # the schedule's 0.4 .. 0.8
    assert engine.train.meta["kicks"] == engine.rec.meta["kicks"]
    # With a segment starting at each push the refit leaves about the encoder noise (the
    # unmodelled dry friction is small); without, ~20x the noise in theta.
    theta_rms = float(np.sqrt(np.mean(nominal.train_residual[:, 1] ** 2)))
    assert theta_rms < 3.0 * noise[1]


def test_merge_keeps_one_push_per_window_the_larger_jump():
    a = [(1.0, 0.4), (3.0, -0.5)]
    b = [(1.004, 0.45), (2.0, 0.3)]
    assert kicks.merge_jumps(a, b, DT) == [(1.004, 0.45), (2.0, 0.3), (3.0, -0.5)]
    assert kicks.merge_jumps([], [], DT) == []
