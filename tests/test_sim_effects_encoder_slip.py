"""Pivot-encoder slip at cart reversals: reversal detection and the step measurement model."""
import numpy as np
import pytest

from ipb_sim.effects.encoder_slip import (MAX_EVENTS, REVERSAL_HYSTERESIS, PendulumEncoderSlip,
                                          cart_reversal_times, event_params)
from ipb_sim.plant import Plant
from ipb_sim.terms import TermError
from sim_effects_rigs import thesis

T = np.arange(0.0, 4.0, 0.002)


def test_reversals_of_a_sine_are_its_extrema():
    freq = 1.25  # Hz: extrema at (2k + 1) / (4 f)
    x = 0.1 * np.sin(2 * np.pi * freq * T)
    times = cart_reversal_times(T, x)
    expected = (2 * np.arange(10) + 1) / (4 * freq)
    np.testing.assert_allclose(times, expected[expected < T[-1] - 0.05], atol=0.002)


def test_jitter_below_the_hysteresis_is_not_a_reversal():
    rng = np.random.default_rng(3)
    x = 0.49 * REVERSAL_HYSTERESIS * rng.uniform(-1.0, 1.0, T.size)  # peak to peak < hysteresis
    assert cart_reversal_times(T, x).size == 0


def test_monotonic_motion_has_no_reversal():
    assert cart_reversal_times(T, 0.1 * T).size == 0


@pytest.mark.parametrize("events, expected_total", [(3, 0.03), (4, 0.03), (6, 0.03 * 4 / 6)])
def test_measured_angle_steps_at_the_first_events_reversals(events, expected_total):
    x = 0.05 * np.sin(2 * np.pi * 0.5 * T)  # reversals at 0.5, 1.5, 2.5, 3.5 s
    q = np.stack([x, np.zeros_like(x)], axis=1)
    offset = 0.03
    measured = PendulumEncoderSlip(events=events, offset=offset).transform_measurement(T, q)
    step = offset / events
    n_events = np.minimum(np.searchsorted([0.5, 1.5, 2.5, 3.5], T, side="right"), events)
    np.testing.assert_allclose(measured[:, 1], step * n_events, atol=1e-12)
    assert measured[-1, 1] == pytest.approx(expected_total)
    np.testing.assert_array_equal(measured[:, 0], x)


def test_slip_is_linear_in_offset_and_leaves_the_true_motion_alone():
    t = np.arange(0.0, 3.0, 0.002)
    u = 4.0 * np.sign(np.sin(2 * np.pi * 1.0 * t))
    plain = Plant(thesis(), compiled=False)
    states = plain.simulate([0, 0, 0, 0], t, u)
    measured = []
    for offset in (0.01, 0.02):
        plant = Plant(thesis([{"name": "pendulum_encoder_slip", "events": 4, "offset": offset}]),
                      compiled=False)
        np.testing.assert_array_equal(plant.simulate([0, 0, 0, 0], t, u), states)
        measured.append(plant.measure(t, states)[:, 1] - states[:, 1])
    np.testing.assert_allclose(measured[1], 2 * measured[0], atol=1e-12)
    assert measured[1][-1] == pytest.approx(0.02)


def test_zero_events_means_no_slip():
    q = np.stack([0.05 * np.sin(2 * np.pi * T), np.zeros_like(T)], axis=1)
    out = PendulumEncoderSlip(events=0, offset=1.0).transform_measurement(T, q)
    np.testing.assert_array_equal(out, q)


@pytest.mark.parametrize("events", [-1, 2.5])
def test_events_must_be_a_whole_number(events):
    with pytest.raises(TermError, match="events"):
        PendulumEncoderSlip(events=events, offset=0.1)


def test_events_jump_by_their_own_sizes_at_their_times():
    q = np.zeros((T.size, 2))
    term = PendulumEncoderSlip(**event_params([0.5, 2.0, 1.2], [0.003, 0.001, -0.002]))
    out = term.transform_measurement(T, q)[:, 1]
    expected = 0.003 * (T >= 0.5) - 0.002 * (T >= 1.2) + 0.001 * (T >= 2.0)
    np.testing.assert_allclose(out, expected, atol=1e-15)
    times, sizes = term.events()
    np.testing.assert_array_equal(times, [0.5, 1.2, 2.0])
    np.testing.assert_array_equal(sizes, [0.003, -0.002, 0.001])


def test_unnamed_slots_are_zero_and_left_out_of_the_rig_form():
    term = PendulumEncoderSlip(time_3=1.0, size_3=0.002)
    assert term.params["size_1"] == 0.0 and term.params["events"] == 0.0
    assert term.to_dict() == {"name": "pendulum_encoder_slip", "time_3": 1.0, "size_3": 0.002}
    assert PendulumEncoderSlip(**{k: v for k, v in term.to_dict().items() if k != "name"}).params == term.params


def test_uniform_and_event_slips_add():
    x = 0.05 * np.sin(2 * np.pi * 0.5 * T)  # reversals at 0.5, 1.5, 2.5, 3.5 s
    q = np.stack([x, np.zeros_like(x)], axis=1)
    both = PendulumEncoderSlip(events=2, offset=0.02, time_1=3.0, size_1=0.005).transform_measurement(T, q)
    uniform = PendulumEncoderSlip(events=2, offset=0.02).transform_measurement(T, q)
    np.testing.assert_allclose(both[:, 1] - uniform[:, 1], 0.005 * (T >= 3.0), atol=1e-15)


def test_too_many_events_are_rejected():
    with pytest.raises(TermError, match="at most"):
        event_params(np.arange(MAX_EVENTS + 1.0), np.ones(MAX_EVENTS + 1))


def test_event_times_are_on_the_recordings_clock_which_may_start_before_zero():
    """A recording whose first (jittered) stamp is at -1.6 ms can slip right there."""
    slip = PendulumEncoderSlip(time_1=-0.0016, size_1=0.001)
    t = np.array([-0.002, -0.0016, 0.0, 0.002])
    assert list(slip.slip(t, np.zeros(4))) == [0.0, 0.001, 0.001, 0.001]
